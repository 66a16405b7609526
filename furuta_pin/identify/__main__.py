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
from typing import TYPE_CHECKING

from furuta_pin.cli import Parser, add_max_bytes, add_overwrite, guard_paths, number
from furuta_pin.errors import FurutaError
from furuta_pin.validate import Bound, require_number

if TYPE_CHECKING:
    from furuta_pin.identify.data import MeasuredLog
    from furuta_pin.identify.pipeline import Identification, IdentifyConfig

__all__ = ["main"]

HOLDOUT_RANGE = (0.05, 0.6)  # [-] the allowed --holdout fractions


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m furuta_pin.identify", description=__doc__.splitlines()[2])
    p.add_argument(
        "log",
        nargs="+",
        help="canonical CSV log(s): t, theta_arm, theta_pend, tau [, voltage, current, dtheta_*, segment]; "
        "several logs are pooled as segments",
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
        "--cutoff", type=number(), default=2.5, help="residual filter corner frequency [Hz] (default 2.5)"
    )
    p.add_argument("--no-sim", action="store_true", help="skip the open-loop simulations (sim_rmse)")
    p.add_argument(
        "--multi-turn",
        action="store_true",
        help="the angles are radians of a rig that turned more than 100 rad: skip the range test for degrees",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="log the selection rounds")
    add_max_bytes(p)
    add_overwrite(p)
    p.add_argument(
        "--save-model", metavar="DIR", help="write DIR/model.urdf and DIR/effects.json (a new folder)"
    )
    p.add_argument("--model", metavar="DIR", help="a saved model (from --save-model) as the model of the rig")
    p.add_argument("--validate", action="store_true", help="with --model: fit nothing, report DIR's errors")
    p.add_argument(
        "--candidate",
        action="append",
        default=[],
        metavar="EXPR",
        help="a torque expression to try as an effect, e.g. 'arm: sin(24*theta_arm + 0.3)' (repeatable)",
    )
    return p


PLOT_FILES = ("residual_time.png", "residual_velocity.png", "residual_features.png", "simulation.png")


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


def _options(args: argparse.Namespace) -> None:
    """Check the model-file options before any work (raises DataError)."""
    from furuta_pin.errors import DataError
    from furuta_pin.identify.candidate import CandidateEffect
    from furuta_pin.identify.saved_model import check_save_target

    for text in args.candidate:
        CandidateEffect(text)
    if args.validate and not args.model:
        raise DataError("--validate needs --model DIR (the saved model to check)")
    if args.model and (args.urdf or args.rig):
        raise DataError("--model DIR replaces --urdf and --rig; give one of them")
    if args.validate and (args.save_model or args.candidate):
        raise DataError("--validate fits nothing: it takes neither --save-model nor --candidate")
    if args.save_model:
        check_save_target(
            args.save_model,
            [*args.log, *([args.report] if args.report else [])],
            overwrite=args.overwrite,
            allow="--overwrite",
        )


def _validate(args: argparse.Namespace, config: IdentifyConfig, log: MeasuredLog) -> dict[str, object]:
    from furuta_pin.identify.pipeline import validate
    from furuta_pin.identify.report import validation_dict
    from furuta_pin.identify.saved_model import load_saved_model

    saved = load_saved_model(args.model)
    return validation_dict(validate(log, saved, config))


def _save(args: argparse.Namespace, ident: Identification) -> dict[str, str]:
    from furuta_pin.identify.saved_model import write_saved_model

    final = ident.final
    stderr = ident.stderr or [{} for _ in final.active]
    effects = list(zip(final.active, final.coeffs, final.params, stderr))
    paths = write_saved_model(
        args.save_model,
        ident.model,
        ident.base,
        final.beta,
        effects,
        ident.log.ts,
        ident.log.source,
        inputs=list(args.log),
        overwrite=args.overwrite,
        log_t=ident.log.t,
        beta_se=final.beta_se if final.beta_se.size else None,
    )
    return {"model": str(paths["urdf"]), "effects": str(paths["effects"])}


#: The parameter ``--effect NAME=VALUE`` sets, for the effects with one main parameter.
MAIN_PARAM = {
    "viscous_arm": "b",
    "viscous_pendulum": "b",
    "torque_gain": "gain",
    "input_delay": "samples",
    "arm_spring": "k",
    "pendulum_offset": "offset",
    "cogging": "amplitude",
}
COGGING_PERIODS = 24  # [-] default periods per turn of ``--effect cogging=AMP``

#: The parameters of each ``--effect`` of ``synth`` (those of
#: :func:`furuta_pin.identify.synthetic.generate`): name -> (required, optional), each
#: parameter with its bound.
EFFECT_PARAMS: dict[str, tuple[dict[str, Bound], dict[str, Bound]]] = {
    "viscous_arm": ({"b": "non_negative"}, {}),
    "coulomb_arm": ({"tau_pos": "non_negative", "tau_neg": "non_negative"}, {}),
    "lugre_arm": (
        {
            "sigma0": "positive",
            "sigma1": "non_negative",
            "tau_c": "non_negative",
            "tau_s": "non_negative",
            "v_s": "positive",
        },
        {},
    ),
    "viscous_pendulum": ({"b": "non_negative"}, {}),
    "torque_gain": ({"gain": "positive"}, {}),
    "input_delay": ({"samples": "non_negative"}, {}),
    "arm_spring": ({"k": "non_negative"}, {"theta_rest": "any"}),
    "pendulum_offset": ({"offset": "any"}, {}),
    "base_tilt": ({}, {"tilt_x": "any", "tilt_y": "any"}),
    "motor_electrical": ({"km": "positive", "r": "positive", "l": "positive"}, {}),
    "cogging": ({"amplitude": "any"}, {"periods": "positive"}),
}


def _synth_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m furuta_pin.identify synth", description="write a synthetic identification log")
    p.add_argument("--rig", default=None, help="preset rig (default: the package's default rig)")
    p.add_argument(
        "--effect",
        action="append",
        default=[],
        metavar="NAME[:PARAM]=VALUE",
        help="a true effect: viscous_arm=3e-4, coulomb_arm:tau_pos=2e-3 with coulomb_arm:tau_neg=1.5e-3, "
        "cogging=2e-3, cogging:periods=36 (repeatable)",
    )
    p.add_argument(
        "--outside", action="append", default=[], metavar="EXPR", help="a torque outside the library [N m]"
    )
    p.add_argument("--duration", type=float, default=12.0, help="log length [s] (default 12)")
    p.add_argument("--seed", type=int, default=0, help="excitation seed (default 0)")
    p.add_argument("--errors", action="store_true", help="the true rig differs from the preset (+-10 %%)")
    p.add_argument("--out", required=True, help="the CSV log to write (a new file)")
    add_overwrite(p)
    return p


def _effects(items: list[str]) -> dict[str, dict[str, float]]:
    """``NAME[:PARAM]=VALUE`` items -> effect parameters (raises DataError)."""
    from furuta_pin.errors import DataError

    out: dict[str, dict[str, float]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        name, _, param = key.partition(":")
        name = name.strip()
        param = param.strip() or MAIN_PARAM.get(name, "")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not param or not math.isfinite(number):
            raise DataError(
                f"--effect {item!r}: expected NAME=VALUE (one-parameter effects: {', '.join(MAIN_PARAM)}) "
                "or NAME:PARAM=VALUE with a finite number"
            )
        out.setdefault(name, {})[param] = number
    for name, params in out.items():
        if name not in EFFECT_PARAMS:
            raise DataError(f"--effect {name}: unknown effect; expected one of {', '.join(EFFECT_PARAMS)}")
        required, optional = EFFECT_PARAMS[name]
        form = ", ".join(f"{name}:{k}=VALUE" for k in (*required, *optional))
        unknown = sorted(set(params) - set(required) - set(optional))
        missing = [k for k in required if k not in params]
        if unknown or missing:
            what = (
                f"unknown parameter(s) {', '.join(unknown)}" if unknown else f"missing {', '.join(missing)}"
            )
            optional_text = f" ({', '.join(optional)} optional)" if optional else ""
            raise DataError(f"--effect {name}: {what}; expected {form}{optional_text}")
        for k, given in params.items():
            require_number(f"--effect {name}:{k}", given, bound={**required, **optional}[k], error=DataError)
    periods = out.get("cogging", {}).get("periods", 1.0)
    if not periods.is_integer():
        raise DataError(
            f"--effect cogging:periods must be a whole number of periods per turn, got {periods:g}"
        )
    return out


def synth_main(argv: list[str]) -> int:
    """``python -m furuta_pin.identify synth ...``: write a synthetic log; returns the exit status."""
    try:
        args = _synth_parser().parse_args(argv)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except FurutaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        from pathlib import Path

        from furuta_pin.description.rig import DEFAULT_RIG
        from furuta_pin.errors import DataError
        from furuta_pin.identify.candidate import parse_candidate
        from furuta_pin.identify.data import write_log
        from furuta_pin.identify.synthetic import STANDARD_PARAM_ERRORS, SyntheticSpec, generate

        out = Path(args.out)
        guard_paths(outputs={"--out": out}, overwrite=args.overwrite)
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise DataError(f"--duration must be a number of seconds > 0, got {args.duration!r}")
        for text in args.outside:
            parse_candidate(text)
        effects = _effects(args.effect)
        cog = effects.pop("cogging", None)
        ripple = None
        if cog is not None:
            unknown = sorted(set(cog) - {"amplitude", "periods"})
            if unknown or "amplitude" not in cog:
                raise DataError(
                    "--effect cogging: expected cogging=AMPLITUDE [N m] and optionally cogging:periods=N"
                )
            ripple = (cog["amplitude"], int(cog.get("periods", COGGING_PERIODS)))
        spec = SyntheticSpec(
            rig=args.rig or DEFAULT_RIG,
            duration=args.duration,
            effects=effects,
            ripple=ripple,
            outside=tuple(args.outside),
            seed=args.seed,
            param_errors=dict(STANDARD_PARAM_ERRORS) if args.errors else {},
        )
        log = generate(spec)
        write_log(log, out, {"synthetic": log.source})
    except (FurutaError, OSError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {log.n} samples ({args.duration:g} s) to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "synth":
        return synth_main(argv[1:])
    parser = _parser()
    try:
        args = parser.parse_args(argv)
        _holdout(args.holdout)
        # every input and output before the pipeline runs (docs/reliability.md)
        guard_paths(
            inputs=[*args.log, args.urdf],
            outputs={"--report": args.report},
            output_dirs={"--plots": (args.plots, PLOT_FILES)},
            max_bytes=args.max_bytes,
            overwrite=args.overwrite,
        )
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except FurutaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.verbose:
        logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        from furuta_pin.description.rig import DEFAULT_RIG, get_rig
        from furuta_pin.identify.pipeline import IdentifyConfig, identify
        from furuta_pin.identify.regression import RegressionConfig
        from furuta_pin.identify.report import summary, to_dict, write_json
        from furuta_pin.identify.segments import read_logs
        from furuta_pin.model.dynamics import FurutaModel

        _options(args)
        config = IdentifyConfig(
            regression=RegressionConfig(cutoff=args.cutoff, holdout=_holdout(args.holdout)),
            simulate=not args.no_sim,
            candidates=tuple(args.candidate),
        )
        log = read_logs(args.log, multi_turn=args.multi_turn, max_bytes=args.max_bytes, lift="--max-bytes")
        if args.validate:
            from furuta_pin.identify.report import validation_summary

            report = _validate(args, config, log)
            report["files"] = {"report": args.report} if args.report else {}
            if args.report:
                write_json(report, args.report)
            print(validation_summary(report))
            return 0
        if args.model:
            from furuta_pin.identify.saved_model import load_saved_model

            model = load_saved_model(args.model).model
            rig = None
        elif args.urdf:
            model = FurutaModel.from_urdf(args.urdf)
            rig = None
        else:
            rig = get_rig(args.rig or DEFAULT_RIG)
            model = FurutaModel.from_rig(rig)
        ident = identify(log, model, rig, config)
        report = to_dict(ident)
        files: dict[str, str] = {}
        if args.save_model:
            files.update(_save(args, ident))
        if args.plots:
            from furuta_pin.identify.plots import write_plots

            written = write_plots(ident, args.plots)
            files["plots"] = str(args.plots) if written is None else ", ".join(str(p) for p in written)
        if args.report:
            files["report"] = str(args.report)
        report["files"] = files
        if args.report:
            write_json(report, args.report)
    except (FurutaError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(summary(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
