"""``python -m furuta_pin.identify LOG.csv [--urdf RIG.urdf | --rig NAME] [--report R.json] [--plots DIR] [--holdout 0.3]``.

Identifies what the model of a rig lacks from a measured log (docs/identification.md).
Bad input (a malformed log, an unknown rig, a URDF that is not a two-joint Furuta
rig) prints one line ``error: ...`` on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys

from furuta_pin.errors import FurutaError

__all__ = ["main"]

HOLDOUT_RANGE = (0.05, 0.6)  # [-] the allowed --holdout fractions


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m furuta_pin.identify", description=__doc__.splitlines()[2])
    p.add_argument(
        "log", help="canonical CSV log: t, theta_arm, theta_pend, tau [, voltage, current, dtheta_*]"
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--urdf", help="the URDF of the rig as believed")
    src.add_argument("--rig", help="a preset rig name (default: the package's default rig)")
    p.add_argument("--report", help="write the JSON report here")
    p.add_argument("--plots", help="write the plots into this directory")
    p.add_argument(
        "--holdout", default="0.3", help="final fraction of the log held out, in [0.05, 0.6] (default 0.3)"
    )
    p.add_argument(
        "--cutoff", type=float, default=2.5, help="residual filter corner frequency [Hz] (default 2.5)"
    )
    p.add_argument("--no-sim", action="store_true", help="skip the open-loop simulations (sim_rmse)")
    p.add_argument(
        "--multi-turn",
        action="store_true",
        help="the angles are radians of a rig that turned more than 100 rad: skip the range test for degrees",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="log the selection rounds")
    return p


def _holdout(text: str) -> float:
    """The ``--holdout`` fraction; raises DataError unless it is a number in [0.05, 0.6]."""
    from furuta_pin.errors import DataError

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not HOLDOUT_RANGE[0] <= value <= HOLDOUT_RANGE[1]:
        raise DataError(
            f"--holdout {text!r}: expected a fraction in [{HOLDOUT_RANGE[0]:g}, {HOLDOUT_RANGE[1]:g}]"
        )
    return value


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        from furuta_pin.description.rig import DEFAULT_RIG, get_rig
        from furuta_pin.identify.data import read_log
        from furuta_pin.identify.pipeline import IdentifyConfig, identify
        from furuta_pin.identify.regression import RegressionConfig
        from furuta_pin.identify.report import summary, to_dict, write_json
        from furuta_pin.model.dynamics import FurutaModel

        config = IdentifyConfig(
            regression=RegressionConfig(cutoff=args.cutoff, holdout=_holdout(args.holdout)),
            simulate=not args.no_sim,
        )
        log = read_log(args.log, multi_turn=args.multi_turn)
        if args.urdf:
            model = FurutaModel.from_urdf(args.urdf)
            rig = None
        else:
            rig = get_rig(args.rig or DEFAULT_RIG)
            model = FurutaModel.from_rig(rig)
        ident = identify(log, model, rig, config)
        report = to_dict(ident)
        if args.report:
            write_json(report, args.report)
        if args.plots:
            from furuta_pin.identify.plots import write_plots

            write_plots(ident, args.plots)
    except (FurutaError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(summary(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
