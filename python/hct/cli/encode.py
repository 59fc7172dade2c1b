"""``hct encode IMAGE...``: print the code of images."""

from __future__ import annotations

import itertools
import json
import os

from .._json import dumps as strict_dumps
from .common import (
    bag_options,
    choose_code,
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
                    description="Print the code of each IMAGE (--code auto, the default: the kind chosen from the\n"
                                "image). The census kinds (polar for mirror-ring images; panorama; grid for\n"
                                "ordinary cameras) average the image over cells and give one bit per pair of\n"
                                "neighbouring cells (1 when the first is at least as bright). --code hull is the\n"
                                "paper's Hull Census Transform: keypoints peeled into convex hull layers, one bit\n"
                                "per hull vertex (0 when its strength is below the previous vertex clockwise,\n"
                                "else 1), outermost layer first.\n\n"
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


def _chosen(args, images):
    """--code auto: the kind chosen from the first images (one camera), which are given back."""
    from ..codes.choose import FRAMES

    if args.code != "auto":
        return None, images
    first = list(itertools.islice(images, FRAMES))
    if not first:
        return None, iter(())
    return choose_code(args, [img for _, img in first], "encode"), itertools.chain(first, images)


def run_encode(args) -> int:
    from ..codes import encoder_for
    from ..pipeline import Settings

    choice, images = _chosen(args, _encode_images(args))
    kw = settings_kw(args)
    records = []
    for path, img in images:
        mask = choice.mask if choice is not None and choice.mask is not None and args.mask in (None, "auto") \
            else resolve_mask(mask_choice(args), img, path, kind=args.code)
        # One encoder per image: a ring estimated for one image is not another's.
        enc = encoder_for(Settings(**kw, mask=mask))
        enc.prepare([img])
        code, n_kps = enc.encode(enc.pixels(img))
        mask = enc.learned().get("mask", mask)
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
