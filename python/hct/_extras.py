"""Optional dependencies: import them on first use, or say which extra installs them."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtraError", "require"]


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the pip extra.

    Examples
    --------
    >>> str(MissingExtraError("networkx", "graph", "exporting maps as graphs"))
    "exporting maps as graphs needs the optional package 'networkx': pip install 'hull-census[graph]'"
    """

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        super().__init__(
            f"{purpose} needs the optional package {package!r}: pip install 'hull-census[{extra}]'",
            name=package,
        )
        self.package = package
        self.extra = extra


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module``, or raise :class:`MissingExtraError` naming ``extra``.

    Only the module itself being absent is reported this way; an error inside an
    installed module is a real failure and propagates unchanged.

    Examples
    --------
    >>> require("json", "none", "testing").__name__
    'json'
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        top = module.split(".")[0]
        if exc.name not in (module, top):
            raise
        raise MissingExtraError(top, extra, purpose) from None
