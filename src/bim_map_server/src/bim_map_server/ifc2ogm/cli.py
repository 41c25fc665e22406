"""Command line of ifc2ogm: parse options into a ConverterConfig, run it, report the maps."""
import argparse
import sys
import textwrap

from bim_map_server.ifc2ogm.config import DEFAULT_EXCLUDE, ConverterConfig
from bim_map_server.ifc2ogm.errors import InputError
from bim_map_server.ifc2ogm.progress import Progress

DESCRIPTION = """\
Convert an IFC (BIM) model into one 2D occupancy grid map per storey (map_server pgm + yaml), a JSON
sidecar with doors, windows and spaces, a PNG preview, and MODEL.storeys.yaml indexing the storeys.
All storeys share one frame (origin, resolution, size). Each storey is cut at --height above its
floor; when the storey's main floor slab is inclined, the cut follows it."""


def _incline(text):
    storey, sep, angles = text.rpartition("=")
    try:
        about_x, about_y = (float(v) for v in angles.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected STOREY=DEG_ABOUT_X,DEG_ABOUT_Y, got '{text}'") from None
    if not sep or not storey:
        raise argparse.ArgumentTypeError(f"expected STOREY=DEG_ABOUT_X,DEG_ABOUT_Y, got '{text}'")
    return storey, (about_x, about_y)


def build_parser():
    defaults = ConverterConfig(ifc_path="", out_dir="")
    parser = argparse.ArgumentParser(
        prog="ifc2ogm",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="default --exclude list:\n"
        + textwrap.fill(" ".join(DEFAULT_EXCLUDE), width=100, initial_indent="  ", subsequent_indent="  ")
        + "\n\nexit status: 0 maps written, 2 bad input (one error line naming the file; nothing written)",
    )
    parser.add_argument("model", metavar="MODEL.ifc", help="IFC2X3, IFC4 or IFC4X3 file (STEP)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    parser.add_argument(
        "--resolution", type=float, metavar="M", default=defaults.resolution, help="metres per cell (default %(default)s)"
    )
    parser.add_argument(
        "--height",
        type=float,
        metavar="M",
        default=defaults.cut_height,
        help="cut height in m above each storey's floor, the LiDAR height (default %(default)s)",
    )
    parser.add_argument(
        "--storey",
        nargs="+",
        action="extend",
        metavar="NAME",
        help="convert only these storeys (name, id or GlobalId; default: all). The frame still covers all.",
    )
    parser.add_argument(
        "--exclude",
        nargs="+",
        action="extend",
        metavar="ENTITY",
        help="IFC entities left out of the occupied layer; replaces the default list (below). A supertype "
        "excludes its subtypes (element.is_a(name)).",
    )
    parser.add_argument(
        "--padding",
        type=float,
        metavar="M",
        default=defaults.padding,
        help="m of unknown around the building (default %(default)s)",
    )
    parser.add_argument(
        "--no-grid-align",
        action="store_true",
        help="start the grid at a multiple of the resolution; by default it is shifted by a sub-cell offset "
        "that puts the walls' axis-parallel faces on cell boundaries as well as they can be (recorded in the "
        "sidecar as raster.grid_phase_m)",
    )
    parser.add_argument(
        "--incline",
        type=_incline,
        action="append",
        default=[],
        metavar="STOREY=AX,AY",
        help="tilt that storey's cut: the floor rotated AX degrees about world X, then AY about world Y "
        "(overrides the detected inclination; repeatable)",
    )
    parser.add_argument(
        "--no-incline", action="store_true", help="cut every storey level, ignoring inclined floor slabs"
    )
    parser.add_argument(
        "--min-room-area",
        type=float,
        metavar="M2",
        default=defaults.min_room_area,
        help="m²; enclosed pockets smaller than this (wall cavities, shafts) stay unknown (default %(default)s)",
    )
    parser.add_argument(
        "--seal-gaps",
        type=float,
        metavar="M",
        default=defaults.seal_gaps,
        help="m; envelope gaps up to this wide do not connect inside and outside (default %(default)s)",
    )
    parser.add_argument(
        "--frame-id", metavar="FRAME", default=defaults.frame_id, help="frame of the maps in the storey index (default %(default)s)"
    )
    parser.add_argument(
        "--threads",
        type=int,
        metavar="N",
        default=defaults.geometry_threads,
        help="IfcOpenShell geometry threads (default %(default)s: more were slower on the bundled models)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output (warnings are still shown)")
    return parser


def config_from_args(args):
    return ConverterConfig(
        ifc_path=args.model,
        out_dir=args.out,
        resolution=args.resolution,
        cut_height=args.height,
        storeys=args.storey,
        exclude=tuple(args.exclude) if args.exclude else DEFAULT_EXCLUDE,
        padding=args.padding,
        align_grid=not args.no_grid_align,
        auto_incline=not args.no_incline,
        incline=dict(args.incline),
        min_room_area=args.min_room_area,
        seal_gaps=args.seal_gaps,
        frame_id=args.frame_id,
        geometry_threads=args.threads,
    )


def report(result, stream):
    """One line per storey: where the map and preview are and what they hold."""
    frame = result.frame
    print(f"ifc2ogm: {len(result.maps)} storey maps of {result.model}, index {result.index_path}", file=stream)
    for m in result.maps:
        print(
            f"  {m.storey.name or m.storey.id}: elevation {m.storey.elevation:.2f} m, "
            f"{frame.width}x{frame.height} cells ({frame.width * frame.resolution:.1f} x "
            f"{frame.height * frame.resolution:.1f} m), free {m.free_area_m2:.1f} m², "
            f"map {m.files['yaml']}, preview {m.files['png']}",
            file=stream,
        )


def main(argv=None) -> int:
    # A path that is not UTF-8 (an --out folder named in Latin-1) is printed back as the bytes it was given.
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="surrogateescape")
    args = build_parser().parse_args(argv)
    try:
        from bim_map_server.ifc2ogm.pipeline import convert

        result = convert(config_from_args(args), Progress(quiet=args.quiet))
    except InputError as error:
        print(f"ifc2ogm: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ifc2ogm: interrupted", file=sys.stderr)
        return 130
    report(result, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
