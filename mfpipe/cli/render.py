"""`mfpipe render`: render a pipeline to an image, with progress, notes and exit codes.

SIGINT and SIGTERM write the frames so far and exit with 128 + the signal number (130, 143); a
second one, or one before the first frame, stops at once and writes nothing. A run whose
agreement check is over tolerance writes its image and exits 1.
"""

from __future__ import annotations

import argparse
import sys
from textwrap import fill

from mfpipe.cli import scene_flags, text, values
from mfpipe.cli.output import RULE, output_path
from mfpipe.cli.parser import AddCommand
from mfpipe.cli.progress import Progress
from mfpipe.stop_signals import Interrupted, StopRequests


def say(line: str) -> None:
    """One line on stderr, at once."""
    print(line, file=sys.stderr, flush=True)


def cmd_render(args: argparse.Namespace) -> int:
    """Render a pipeline (default: the built-in one) and write the multi-frame image."""
    from mfpipe.blocks import BlockError
    from mfpipe.cluster import SchedulerError
    from mfpipe.render_file import Started, render_to_file

    pipeline = scene_flags.apply(values.pipeline(args.pipeline, args.up), args)
    if args.tile is not None:
        pipeline = pipeline.model_copy(
            update={"output": pipeline.output.model_copy(update={"tile": args.tile})}
        )
    output = output_path(args.output, pipeline.output.path)
    replacing = output.is_file()
    progress = Progress(args.quiet)

    def started(start: Started) -> None:
        for line in text.start_notes(start):
            say(line)
        progress.start(start)

    with StopRequests() as stop:
        try:
            written = render_to_file(
                pipeline,
                output=output,
                backend=args.backend,
                frames=args.frames,
                size=args.size,
                save_frames=args.save_frames or [],
                check_agreement=args.check_agreement,
                profile=args.profile,
                stop=stop,
                started=started,
                progress=progress.update,
                scheduler=args.scheduler,
                tile_progress=progress.tile,
            )
        except (SchedulerError, BlockError) as exc:
            say(f"mfpipe render: {exc}")
            return 2
        except Interrupted as exc:
            say(text.stopped_at_once_line(str(exc), stop.deferred, output))
            return exc.exit_code
        finally:
            progress.close()
    if written.signal is not None and not written.complete:
        say(text.interrupted_line(written))
        if written.missing_tiles:
            say(f"tiles missing (left transparent): {values.ranges(written.missing_tiles)}")
        return 128 + written.signal
    if replacing:
        say(f"note: replaced the existing {output}")
    for line in text.written_lines(written):
        say(line)
    if not written.agreed:
        return 1
    return 0 if written.signal is None else 128 + written.signal


def register(add: AddCommand) -> None:
    """The render subcommand."""
    p = add("render", cmd_render, "render a pipeline (default: the built-in city) to an image")
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = HELP
    p.add_argument(
        "pipeline",
        nargs="?",
        metavar="PIPELINE",
        help="a pipeline (.yaml, .yml or .json), a mesh file (.obj, .ply, .stl, .glb, .gltf, "
        "...; drawn with the city's effects and camera), or nothing: the built-in city",
    )
    p.add_argument("-o", "--output", metavar="FILE|DIR/", help="the image file, or a folder")
    p.add_argument(
        "--backend",
        type=values.backends,
        help="backend name, e.g. moderngl, warp, warp:cuda; or a preference list, moderngl,warp",
    )
    p.add_argument(
        "--frames",
        type=values.frames_or_auto,
        help="override the frame count n; auto: stop by the error estimate",
    )
    p.add_argument("--size", type=values.size, help="override the output size, WxH")
    p.add_argument(
        "--tile",
        type=values.tile,
        metavar="WxH|auto|none",
        help="render in tiles of WxH streamed into the file (output.tile; auto: when the "
        "image does not fit memory)",
    )
    p.add_argument(
        "--up",
        choices=("auto", "y", "z"),
        help="for a mesh file: the file axis that is up (auto: y for .obj, .gltf, .glb; z else)",
    )
    _run_flags(p)
    scene_flags.register(p)


def _run_flags(p: argparse.ArgumentParser) -> None:
    """The flags of how the render runs: a check, stages, a profile, a scheduler, quiet."""
    p.add_argument(
        "--check-agreement",
        nargs="?",
        const=True,
        metavar="BACKEND",
        help="render the same frames on a second backend (BACKEND, else the next of the "
        "pipeline's backends) and compare (agreement.check, else at the last frame); exit 1 "
        "over tolerance, after writing the image",
    )
    p.add_argument(
        "--save-frames",
        type=values.frame_list,
        metavar="1,4,16,64",
        help="also write these progressive stages and a side-by-side strip",
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="time every pass (synchronised, a little slower) and print the per-pass table",
    )
    p.add_argument(
        "--scheduler",
        type=values.scheduler,
        metavar="local[:N]|ADDRESS",
        help=values.SCHEDULER_HELP
        + "; the frames go to its workers in blocks, merged in order (tiled: a task per tile)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


HELP = f"""{fill(RULE)}

examples:
  mfpipe render                                   # the built-in city -> render.png
  mfpipe render examples/voronoi.yaml -o outdir/  # -> outdir/voronoi.png
  mfpipe render --azimuth 30 --elevation 40 --effects aa,ssao -o city.jpg
"""
"""The epilog of `mfpipe render --help`: the output rule and three examples."""
