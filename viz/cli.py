"""Command line of the views, and the flags the simulator's command line borrows.

``python -m furuta_pin.viz replay sim.csv --html out.html`` writes the HTML
replay of a saved run (``--meshcat`` streams it to a live view instead, or as
well); ``python -m furuta_pin.viz plot sim.csv [--out fig.png]`` redraws the
simulator's figure from it.

The simulator's command line gets the same view flags (``--meshcat``,
``--zmq-url``, ``--speed``, ``--meshcat-wait``, ``--meshcat-timeout``, ``--html``,
``--fps``) with
:func:`add_viz_arguments`, and acts on them with :func:`handle_viz_arguments`::

    add_viz_arguments(parser)                       # when building the parser
    status = handle_viz_arguments(args, model, log)  # after the run
    if status: return status
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from pathlib import Path
from typing import Any, TextIO

from furuta_pin.budget import MAX_FRAMES, require_within
from furuta_pin.cli import Parser, UsageError, add_max_bytes, exit_status, guard_paths
from furuta_pin.errors import FurutaError

__all__ = ["add_viz_arguments", "check_frames", "handle_viz_arguments", "main"]

CONNECT_TIMEOUT = 5.0  # [s] wait for a meshcat server when --meshcat-timeout is not given

_log = logging.getLogger(__name__)

PROG = "python -m furuta_pin.viz"


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _output_file(text: str) -> Path:
    """An output file whose folder exists and that is not a folder itself (checked before the run)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(
            f"{text} is a directory; expected a file name such as {path / 'out.html'}"
        )
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: folder {path.parent} does not exist")
    return path


def add_viz_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the view flags to a command line (the simulator's, or ``replay``'s)."""
    group = parser.add_argument_group("views")
    group.add_argument(
        "--meshcat",
        action="store_true",
        help="stream the run to a live meshcat view (starts a server on localhost and prints its URL)",
    )
    group.add_argument(
        "--zmq-url",
        metavar="URL",
        default=None,
        help="stream to a running meshcat server at this ZeroMQ URL, e.g. tcp://127.0.0.1:6000 "
        "(implies --meshcat)",
    )
    group.add_argument(
        "--speed",
        type=_positive_float,
        default=1.0,
        metavar="X",
        help="live view at X times real time (default 1)",
    )
    group.add_argument(
        "--meshcat-wait",
        action="store_true",
        help="wait until a browser has the live view open before streaming",
    )
    group.add_argument(
        "--meshcat-timeout",
        type=_positive_float,
        default=None,
        metavar="S",
        help="give up on an unreachable meshcat server after S seconds (default 5), and close the live "
        "view of a run S seconds after it ends (default: it stays up until Ctrl-C; Enter replays)",
    )
    group.add_argument(
        "--html",
        type=_output_file,
        default=None,
        metavar="FILE",
        help="write a self-contained HTML replay (meshcat animation; opens offline)",
    )
    group.add_argument(
        "--fps",
        type=_positive_float,
        default=30.0,
        help="frames per second of run time in the views (default 30)",
    )
    group.add_argument(
        "--max-frames",
        type=int,
        default=MAX_FRAMES,
        metavar="N",
        help=f"most frames of a view (duration x fps; default {MAX_FRAMES})",
    )


def check_frames(args: argparse.Namespace, duration: float) -> None:
    """Refuse views of more than ``--max-frames`` frames before the run (``duration * fps + 1``)."""
    if args.html is None and not args.meshcat and args.zmq_url is None:
        return
    if args.max_frames <= 0:
        raise UsageError(f"--max-frames must be a whole number > 0, got {args.max_frames}")
    require_within(
        f"frames ({duration:g} s x {args.fps:g} fps)",
        math.floor(duration * args.fps) + 1,
        args.max_frames,
        "--max-frames",
    )


def handle_viz_arguments(
    args: argparse.Namespace,
    model: Any,
    log: Any,
    *,
    out: TextIO | None = None,
    err: TextIO | None = None,
    keep_open: bool = False,
) -> int:
    """Act on the view flags after a run: write the HTML replay, stream the live view.

    Args:
        args: the parsed flags of :func:`add_viz_arguments`.
        model: the rig's :class:`~furuta_pin.model.dynamics.FurutaModel`.
        log: the run (the simulator's log).
        out: where to print the URL and the files written (default stdout).
        err: where to print errors (default stderr).
        keep_open: after the run, keep a server started here up (:func:`~furuta_pin.viz.live.hold`)
            until Ctrl-C or ``--meshcat-timeout``, replaying the run on Enter.

    Returns:
        0 on success (a Ctrl-C that ends the hold included), 2 on bad input (an ``error: ...``
        line was printed), 130 if interrupted while streaming.
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    try:
        if args.html is not None:
            from furuta_pin.viz.replay import write_html

            path = write_html(model, log, args.html, fps=args.fps)
            print(f"wrote {path}", file=out, flush=True)
        if args.meshcat or args.zmq_url is not None:
            from furuta_pin.viz.live import LiveView, hold, stream

            timeout = args.meshcat_timeout
            with LiveView(args.zmq_url, timeout=CONNECT_TIMEOUT if timeout is None else timeout) as view:
                stays = keep_open and view.server is not None
                until = "Ctrl-C" + ("" if timeout is None else f" or {timeout:g} s")

                def ready(v: Any) -> None:
                    print(f"meshcat: open {v.web_url}", file=out, flush=True)
                    if stays:
                        print(f"meshcat: the view stays up after the run until {until}", file=out, flush=True)
                    if args.meshcat_wait:
                        print("meshcat: waiting for a browser to open the page...", file=out, flush=True)
                        v.wait_for_browser()

                stream(model, log, speed=args.speed, view=view, fps=args.fps, on_ready=ready)
                if stays:
                    print(
                        f"meshcat: run shown; Enter replays it, {until} closes the view", file=out, flush=True
                    )
                    try:
                        why = hold(
                            view,
                            lambda: stream(model, log, speed=args.speed, view=view, fps=args.fps),
                            timeout=timeout,
                        )
                    except KeyboardInterrupt:
                        why = "Ctrl-C"
                    print(f"meshcat: view closed ({why})", file=out, flush=True)
    except FurutaError as exc:
        print(f"error: {exc}", file=err, flush=True)
        return 2
    except KeyboardInterrupt:
        print("interrupted; the meshcat server was stopped", file=err, flush=True)
        return 130
    return 0


def read_csv_log(path: Path, max_bytes: int) -> Any:
    """The saved run at ``path`` (a ``sim.csv``), read within ``--max-bytes``."""
    from furuta_pin.sim.log import read_csv

    return read_csv(path, max_bytes=max_bytes, lift="--max-bytes")


def _model_for(log: Any, rig: str | None) -> Any:
    from furuta_pin.description.rig import DEFAULT_RIG
    from furuta_pin.model.dynamics import load_model

    name = rig if rig is not None else getattr(log, "meta", {}).get("rig")
    return load_model(name if name else DEFAULT_RIG)


def _save_figure(log: Any, out: Path) -> Path:
    """The simulator's figure of a run (:func:`furuta_pin.viz.figures.plot_run`).

    The homoclinic orbit is drawn for the log's preset rig when its metadata names one.
    """
    from furuta_pin.description.rig import PRESETS
    from furuta_pin.model.closed_form.hernandez_guzman import TextbookParams
    from furuta_pin.viz.figures import plot_run

    meta = getattr(log, "meta", {})
    rig = PRESETS.get(meta.get("rig", ""))
    params = TextbookParams.from_rig(rig) if rig is not None else None
    title = " / ".join(v for v in (meta.get("rig"), meta.get("controller")) if v) or None
    return Path(plot_run(log, out, params=params, title=title))


def _parser() -> argparse.ArgumentParser:
    parser = Parser(prog=PROG, description="Views of a saved run (sim.csv).")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    rp = sub.add_parser(
        "replay",
        help="HTML replay (--html) or live view (--meshcat) of a saved run",
        description="Draw a saved run: a self-contained HTML replay (--html) and/or a live meshcat view.",
    )
    rp.add_argument("csv", type=Path, help="the run's sim.csv")
    rp.add_argument("--rig", default=None, help="preset name or URDF path (default: the log's rig)")
    add_viz_arguments(rp)
    add_max_bytes(rp)
    pp = sub.add_parser("plot", help="redraw the simulator's PNG figure from a saved run")
    pp.add_argument("csv", type=Path, help="the run's sim.csv")
    pp.add_argument("--out", type=_output_file, default=None, help="PNG file (default: next to the CSV)")
    add_max_bytes(pp)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line: ``replay sim.csv --html out.html`` or ``plot sim.csv [--out fig.png]``."""
    try:
        args = _parser().parse_args(argv)
        if args.command == "replay" and args.html is None and not args.meshcat and args.zmq_url is None:
            raise UsageError("replay: give --html FILE and/or --meshcat (or --zmq-url URL)")
        rig_file = None
        if args.command == "replay" and args.rig is not None:
            from furuta_pin.description.rig import PRESETS

            rig_file = args.rig if args.rig not in PRESETS and os.path.lexists(args.rig) else None
        if args.command == "plot":
            args.out = args.out if args.out is not None else args.csv.with_suffix(".png")
            outputs = {"--out": args.out}
        else:
            outputs = {"--html": args.html}
        guard_paths(inputs=[args.csv, rig_file], outputs=outputs, max_bytes=args.max_bytes)
        log = read_csv_log(args.csv, args.max_bytes)
        if args.command == "replay":
            check_frames(args, float(log.t[-1] - log.t[0]))
            model = _model_for(log, args.rig)
            return handle_viz_arguments(args, model, log)
        path = _save_figure(log, args.out)
        print(f"wrote {path}")
        return 0
    except (SystemExit, FurutaError, OSError) as exc:
        return exit_status(exc)
