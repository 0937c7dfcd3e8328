"""Semi-singular and nonsingular regions of the planar arm (paper Figures 2-6).

Samples det(D D^T) over the joint space of the arm (the base joint is not
sampled: the measure does not depend on it), flags the singular cells --
|det(D D^T)| <= eps or a sign change of det D between neighbouring samples --
and maps them to Cartesian space. Draws the semi-singular and nonsingular
annuli about the base beside the joint-space map, and writes the figure
(PNG), the map (NPZ) and summary.json into --out.

Example:
    freeswing regions --table III --passive 3 --paths --out out/table3
"""

from __future__ import annotations

import argparse
import sys

from freeswing.analysis.singularity import DEFAULT_RESOLUTION_DEG
from freeswing.experiments.regions import intervals_text, region_study
from freeswing.scenarios.common import (
    add_arm_arguments,
    add_output_arguments,
    adds_options,
    arm_from_arguments,
    check_parsed,
    progress,
    progress_bar,
)
from freeswing.scenarios.files import region_files
from freeswing.scenarios.output import OutputFolder
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import DEFAULT_SINGULARITY_THRESHOLD

COMMAND = "regions"
HELP = "semi-singular and nonsingular Cartesian regions of the arm (Figures 2-6)"
DEFAULT_OUT = "out/regions"


class MapProgress:
    """Adapts singularity_map's progress(rows_done, rows_total) to a tqdm bar."""

    def __init__(self, quiet: bool):
        self._quiet = quiet
        self._bar = None
        self._done = 0

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            self._bar = progress_bar(total, "regions: singularity map", quiet=self._quiet)
        self._bar.update(done - self._done)
        self._done = done

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._bar is not None:
            self._bar.close()


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    add_arm_arguments(parser)
    parser.add_argument(
        "--resolution",
        type=float,
        default=DEFAULT_RESOLUTION_DEG,
        metavar="DEG",
        help=f"joint-space sample spacing in degrees. Default: {DEFAULT_RESOLUTION_DEG}",
    )
    parser.add_argument(
        "--eps",
        type=float,
        default=DEFAULT_SINGULARITY_THRESHOLD,
        help="singular when |det(D D^T)| <= EPS (paper Section 5.1). "
        f"Default: {DEFAULT_SINGULARITY_THRESHOLD:g}",
    )
    parser.add_argument(
        "--paths",
        action="store_true",
        help="draw the paper's line and circle and certify them against the regions",
    )
    add_output_arguments(parser, DEFAULT_OUT)


def run(args: argparse.Namespace) -> int:
    """``freeswing regions``: ``args`` its parsed command line; returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    out = OutputFolder(args.out, COMMAND)
    with MapProgress(quiet=args.quiet) as map_progress:
        study = region_study(
            arm_from_arguments(args, plane="horizontal"),
            resolution_deg=args.resolution,
            eps=args.eps,
            paths=args.paths,
            progress=map_progress,
        )
    smap = study.region_map.singularity_map
    progress(
        args,
        f"regions: {study.title}: {smap.samples:,} samples of "
        f"{', '.join(smap.sampled_joint_names)} at {args.resolution:g} deg "
        f"({smap.method}, {smap.wall_seconds:.2f} s)",
    )
    for name, certificate in study.certificates.items():
        progress(args, f"regions: paper {name}: {certificate.message}")
    files = region_files(study, COMMAND)
    region_map = study.region_map
    progress(
        args,
        f"regions: nonsingular r: {intervals_text(region_map.nonsingular)} (m), "
        f"semi-singular r: {intervals_text(region_map.semi_singular)} (m) "
        f"({study.summary['wall_seconds']:.2f} s)",
    )
    progress(args, f"regions: -> {out.write(files)}")
    return 0


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
