"""``hct encode IMAGE...``: print the code of images."""

from __future__ import annotations

import os

from .._json import dumps as strict_dumps
from .common import (
    bag_options,
    code_options,
    feature_options,
    mask_choice,
    read_image,
    resolve_mask,
    settings_kw,
    verb_parser,
    write_text_output,
)


def add_encode(sub, common, fmt):
    p = verb_parser(sub, "encode", common, fmt,
                    help="print the code of images",
                    description="Print the code of each IMAGE. The census kinds (--code polar, the default, for\n"
                                "mirror-ring images; panorama; grid for ordinary cameras) average the image over\n"
                                "cells and give one bit per pair of neighbouring cells (1 when the first is at\n"
                                "least as bright). --code hull is the paper's Hull Census Transform: keypoints\n"
                                "peeled into convex hull layers, one bit per hull vertex (0 when its strength is\n"
                                "below the previous vertex clockwise, else 1), outermost layer first.\n\n"
                                "Output (stdout): one line per image, 'path<TAB>bits of row/layer 1<SPACE>...';\n"
                                "with --json a list of objects with path, kind, bits, lengths, ranks, n_keypoints\n"
                                "(hull) and hex (the binary form bytes(code)).",
                    example="hct encode frame1.png frame2.png --code grid --json\n"
                            "hct encode frame1.png --code hull --detector orb --layers 3")
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (or ROS bags: every frame)")
    code_options(p)
    feature_options(p)
    bag_options(p.add_argument_group("bags"), odometry=False)
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run_encode)


def _encode_images(args):
    """(name, image) per IMAGE; a bag gives each frame of its topic, named ``bag#index``."""
    from ..io.ros import is_bag

    for path in args.images:
        if os.path.exists(path) and is_bag(path):
            from ..io import read_sequence

            for frame in read_sequence(path, topic=args.topic):
                yield f"{path}#{frame.index}", frame.image
        else:
            yield path, read_image(path)


def run_encode(args) -> int:
    from ..codes import IMAGE_KINDS, options_of
    from ..codes.hull import encode
    from ..features import extract

    kw = settings_kw(args)
    records = []
    for path, img in _encode_images(args):
        mask = resolve_mask(mask_choice(args), img, path, kind=args.code)
        n_kps = None
        if args.code == "hull":
            kps, desc = extract(img, detector=kw["detector"], mask=mask, max_features=args.max_features)
            code = encode(kps, desc, layers=args.layers, strength=args.strength)
            n_kps = len(kps)
        else:
            opts = options_of(args.code, kw["code_options"])
            extra = {"mask": mask} if args.code == "polar" else {}
            code = IMAGE_KINDS[args.code].encode(img, **extra, **opts)
        rec = {
            "path": path,
            "kind": code.kind,
            "bits": list(code.bits),
            "lengths": list(code.lengths),
            "ranks": list(code.ranks),
            "n_keypoints": n_kps,
            "hex": bytes(code).hex(),
        }
        if mask is not None and hasattr(mask, "to_dict"):
            rec["mask"] = mask.to_dict()
        if args.json:
            records.append(rec)
        else:
            # One line per image as soon as it is done: useful on long lists.
            write_text_output(None, f"{path}\t{' '.join(code.bits)}\n")
    if args.json:
        write_text_output(None, strict_dumps(records, indent=2) + "\n")
    return 0
