"""The examples in the docstrings run and give what they show."""

import doctest
import importlib

import numpy as np
import pytest

import hct

MODULES = [
    "hct",
    "hct._core",
    "hct.codes",
    "hct.codes.hull",
    "hct.codes.polar",
    "hct.codes.grid",
    "hct.codes.panorama",
    "hct.codes.base",
    "hct.codes.choose",
    "hct._atomic",
    "hct._datadir",
    "hct.mapinfo",
    "hct.cli.common",
    "hct.features",
    "hct.scene",
    "hct.topomap",
    "hct.closure",
    "hct.mapping",
    "hct.eval.loops",
    "hct.localize",
    "hct.sequence",
    "hct.confidence",
    "hct.pipeline",
    "hct.mapfile",
    "hct.mask",
    "hct.io",
    "hct.io.cold",
    "hct.io.sources",
    "hct.io.header",
    "hct.io.quiet",
    "hct._json",
    "hct.draw",
    "hct.plot",
    "hct.synth",
    "hct._extras",
    "hct.io.ros.bag",
    "hct.io.ros.images",
    "hct.io.ros.odometry",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write here
    module = importlib.import_module(name)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    globs = {"hct": hct, "np": np}
    if name == "hct._core":
        # Compiled objects do not pass DocTestFinder's module check; parse them directly.
        parser = doctest.DocTestParser()
        tests = [
            parser.get_doctest(obj.__doc__, dict(globs), f"{name}.{attr}", None, 0)
            for attr in dir(module)
            if not attr.startswith("_") and (obj := getattr(module, attr)).__doc__
        ]
        tests += [
            parser.get_doctest(meth.__doc__, dict(globs), f"{name}.{cls}.{m}", None, 0)
            for cls in ("Code", "Index")
            for m, meth in vars(getattr(module, cls)).items()
            if not m.startswith("__") and getattr(meth, "__doc__", None)
        ]
    else:
        tests = doctest.DocTestFinder(exclude_empty=True).find(module, name, extraglobs=globs)
    examples = sum(len(t.examples) for t in tests)
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples failed in {name}"
    assert examples > 0, f"{name} has no docstring example"
