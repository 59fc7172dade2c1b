"""``hct show IMAGE -o PNG``: draw an image's code (census cells and bits, or hull layers)."""

from __future__ import annotations

import argparse

from .common import (
    CLIError,
    check_output,
    choose_code,
    code_options,
    feature_options,
    mask_choice,
    positive_int,
    read_image,
    resolve_mask,
    say,
    settings_kw,
    verb_parser,
)


def add_show(sub, common, fmt):
    p = verb_parser(sub, "show", common, fmt,
                    help="draw an image's code: census cells and bits, or hull layers (paper Fig. 1)",
                    description="Draw IMAGE with its code (--code auto, the default: the kind chosen from the\n"
                                "image). The census kinds (polar, panorama, grid) draw the cells over the image:\n"
                                "polar the band circles and sector rays of the mirror ring (--mask, default\n"
                                "auto), panorama and grid the cell rectangles of the field (--field for\n"
                                "panorama); sector / column 0 is orange. A legend band\n"
                                "below gives the kind, cells and bit count, and the bits as a black (0) / white\n"
                                "(1) raster, one row per bit row (the grid kind's single row wrapped at the\n"
                                "columns). --code hull draws the keypoints (small dark circles), each hull layer\n"
                                "as a closed polyline in its own colour, each hull vertex with its census bit\n"
                                "(filled dot = 1, ring = 0, and the digit), the ring mask as yellow circles and a\n"
                                "legend band with the bits of every layer. Output: the PNG file given with -o.",
                    example="hct show omni.jpg -o cells.png --mask auto --cells 32x4\n"
                            "hct show pano.png -o pano.png --code panorama --field 0.2,0.9\n"
                            "hct show omni.jpg -o hull.png --code hull --mask auto --layers 3")
    p.add_argument("image", metavar="IMAGE", help="image file")
    p.add_argument("-o", "--output", required=True, metavar="PNG", help="PNG file to write")
    code_options(p)
    feature_options(p)
    g = p.add_argument_group("drawing")
    g.add_argument("--scale", default="auto", metavar="N|auto",
                   help="integer upscaling; auto makes the short side at least 480 px (default)")
    g.add_argument("--no-legend", action="store_true", help="no legend band under the image")
    g.add_argument("--no-keypoints", action="store_true", help="hull: do not mark every keypoint")
    p.set_defaults(func=run_show)


def run_show(args) -> int:
    from ..draw import draw_cells, draw_hull, save_png

    scale = args.scale
    if scale != "auto":
        try:
            scale = positive_int(scale)
        except argparse.ArgumentTypeError as e:
            raise CLIError(f"argument --scale: {e}") from None
    if args.code != "hull" and args.no_keypoints:
        raise CLIError("--no-keypoints is for --code hull")
    check_output(args.output)
    img = read_image(args.image)
    choice = choose_code(args, [img], None)  # said with the result: an error stays one line
    kw = settings_kw(args)
    mask = choice.mask if choice is not None and choice.mask is not None and args.mask in (None, "auto") \
        else mask_choice(args)
    if args.code in ("panorama", "grid") and mask != "none":
        raise CLIError(f"--mask is for --code polar and hull; --code {args.code} takes --field / the whole image")
    mask = resolve_mask(mask, img, args.image, kind=args.code)
    if args.code == "hull":
        out = draw_hull(img, detector=kw["detector"], strength=args.strength, layers=args.layers,
                        max_features=args.max_features, mask=mask, legend=not args.no_legend,
                        show_keypoints=not args.no_keypoints, scale=scale)
    else:
        from ..codes import encoder_class, options_of

        enc, opts = encoder_class(args.code), options_of(args.code, kw["code_options"])
        code = enc.encode_one(img, mask=mask, **opts)
        out = draw_cells(img, code, **enc.cells_drawn(img.shape, opts, mask), legend=not args.no_legend,
                         scale=scale)
    n = save_png(out, args.output)
    kind = args.code if choice is None else str(choice)
    say(args, f"hct show: {kind}, {out.shape[1]}x{out.shape[0]} PNG, {n} bytes written to {args.output}")
    return 0
