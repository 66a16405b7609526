"""Short and segmented logs: pool recordings, never let the balance span a boundary, and the length rule.

A *segment* is one continuous recording: a log file given on its own, or a run of
equal labels in a log's ``segment`` column. :func:`pool_logs` joins several logs
into one :class:`~.data.MeasuredLog` whose time is re-based to run on (so that the
rest of the tool sees one uniform grid) and whose ``segment`` column says where each
recording starts.

:func:`prepare_segments` then builds the regression data of :mod:`.regression`
segment by segment: the angle smoother and the rates run on each segment alone; the
momentum balance ``(p_{k+1} - p_k) / Ts - mean_k(dL/dq)`` of the interval that spans a
boundary is computed but never used, because the residual filter and its edge
removal (:meth:`SegmentedPrepared.filtered`) act on each segment's intervals alone.
With several segments the *last whole segments* are held out (at least the
``holdout`` fraction of the usable time); with one, its final ``holdout`` fraction.

The length rule (:func:`check_length`) asks only what the estimation needs:

* every segment must outlast the residual filter's settling: its ``edge`` seconds at
  both ends, plus :data:`MIN_ROWS` kept intervals. Shorter segments are listed in the
  report (``segments_left_out``) and left out, never silently;
* the training part must hold at least :data:`TRAIN_FACTOR` independent samples per
  base parameter (both joints), and the held-out part at least :data:`MIN_HOLDOUT`
  (the denominator degrees of freedom of the selection's F-test): the filtered residual
  of noise-equivalent bandwidth ``B`` (:func:`.regression.noise_bandwidth`, 0.90 f_c for
  the 4th-order filter) has ``2 B T`` independent samples per joint in ``T`` seconds
  (the count of the selection's F-test).

One continuous segment is split at the configured hold-out fraction when both parts then
meet the rule; when they do not but the segment's usable time covers both needs together,
the split moves to meet them (:func:`single_split`, logged); otherwise no fraction can, and
the refusal says how many seconds are missing in total. When it refuses, the message says
how many seconds of usable data are missing.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from furuta_pin.errors import DataError
from furuta_pin.files import DEFAULT_MAX_BYTES
from furuta_pin.identify.data import OPTIONAL, UNIFORM_TOL, MeasuredLog, read_log
from furuta_pin.identify.momentum import MomentumRegressor, interval_balance
from furuta_pin.identify.regression import (
    Prepared,
    RegressionConfig,
    _smooth,
    noise_bandwidth,
    prepare,
    rates,
    reading_angles,
)

__all__ = [
    "MIN_HOLDOUT",
    "MIN_ROWS",
    "TRAIN_FACTOR",
    "LeftOut",
    "SegmentedPrepared",
    "check_length",
    "pool_logs",
    "prepare_segments",
    "read_logs",
    "runs",
    "single_split",
]

logger = logging.getLogger(__name__)

MIN_ROWS = 50  # [intervals] kept per segment after the filter's edges
TRAIN_FACTOR = 2.0  # [-] independent training samples (both joints) per base parameter
MIN_HOLDOUT = 4.0  # [-] independent held-out samples (both joints): the F-test's denominator dof
SMOOTH_MIN = 30  # [samples] shortest segment the angle smoother's padding accepts


@dataclass(frozen=True)
class LeftOut:
    """A segment too short for the filter's settling.

    Attributes:
        segment: its index among the log's segments.
        samples: its length [samples].
        seconds: its length [s].
        needed: the shortest segment kept [s].
    """

    segment: int
    samples: int
    seconds: float  # [s]
    needed: float  # [s]

    def as_dict(self) -> dict[str, float | int]:
        """The JSON form."""
        return {
            "segment": self.segment,
            "samples": self.samples,
            "seconds": self.seconds,
            "needed": self.needed,
        }


def runs(labels: np.ndarray | None, n: int) -> list[tuple[int, int]]:
    """Sample ranges ``[start, stop)`` of the runs of equal labels (one run without labels)."""
    if labels is None:
        return [(0, n)]
    change = np.flatnonzero(np.diff(labels) != 0) + 1
    starts = np.concatenate(([0], change))
    stops = np.concatenate((change, [n]))
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def pool_logs(logs: list[MeasuredLog]) -> MeasuredLog:
    """Join logs (and the segments inside each) into one log with a ``segment`` column.

    Time is re-based so that every segment follows the previous one by one period.

    Raises:
        DataError: the sample periods differ by more than 1 %, or the logs do not share
            the optional columns (the message names the log and the column).
    """
    pieces: list[tuple[MeasuredLog, int, int]] = []
    for log in logs:
        for a, b in runs(log.segment, log.n):
            pieces.append((log, a, b))
    ts = float(np.median(np.concatenate([np.diff(lg.t[a:b]) for lg, a, b in pieces if b - a > 1])))
    for lg, a, b in pieces:
        if b - a > 1:
            own = float(np.median(np.diff(lg.t[a:b])))
            if abs(own - ts) > UNIFORM_TOL * ts:
                raise DataError(
                    f"{lg.source}: column 't': sample period {own:.6g} s differs from the pooled logs' {ts:.6g} s; "
                    "expected one period within 1 % (resample with python -m furuta_pin.io)"
                )
    optional = [c for c in OPTIONAL if c != "segment"]
    for name in optional:
        have = [getattr(lg, name) is not None for lg in logs]
        if any(have) and not all(have):
            missing = next(lg.source for lg, h in zip(logs, have) if not h)
            raise DataError(
                f"{missing}: no column '{name}', which the other pooled logs have; expected the same columns"
            )
    cols: dict[str, list[np.ndarray]] = {c: [] for c in ("t", "theta_arm", "theta_pend", "tau", *OPTIONAL)}
    start = 0
    for i, (lg, a, b) in enumerate(pieces):
        m = b - a
        cols["t"].append((start + np.arange(m)) * ts)
        start += m
        for name in ("theta_arm", "theta_pend", "tau", *optional):
            value = getattr(lg, name)
            if value is not None:
                cols[name].append(value[a:b])
        cols["segment"].append(np.full(m, float(i)))
    arrays = {k: np.concatenate(v) for k, v in cols.items() if v}
    ignored = tuple(sorted({c for lg in logs for c in lg.ignored_columns}))
    source = logs[0].source if len(logs) == 1 else f"{logs[0].source} + {len(logs) - 1} more"
    return MeasuredLog(
        **arrays,
        ignored_columns=ignored,
        source=source,
        multi_turn=any(lg.multi_turn for lg in logs),
    )


def read_logs(
    paths: list[str | Path],
    multi_turn: bool = False,
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
    lift: str = "max_bytes",
) -> MeasuredLog:
    """Read one log, or several pooled (:func:`pool_logs`); a log with a ``segment`` column is pooled too.

    ``max_bytes`` caps each file's size and ``lift`` names how the caller raises the cap
    (:func:`~.data.read_log`).
    """
    logs = [read_log(p, multi_turn=multi_turn, max_bytes=max_bytes, lift=lift) for p in paths]
    if len(logs) == 1 and logs[0].segment is None:
        return logs[0]
    return pool_logs(logs)


@dataclass
class SegmentedPrepared(Prepared):
    """:class:`~.regression.Prepared` over several segments; the filter never crosses a boundary.

    Attributes:
        pieces: interval ranges ``[start, stop)`` of the kept segments (the interval
            ``stop - 1 -> stop`` across a boundary is excluded).
        holdout_pieces: how many of the last pieces are held out (0: the single piece is split).
        left_out: segments too short for the filter, left out.
    """

    pieces: list[tuple[int, int]] = field(default_factory=list)
    holdout_pieces: int = 0
    left_out: list[LeftOut] = field(default_factory=list)

    def _parts(self, segment: str) -> list[tuple[int, int]]:
        if self.holdout_pieces == 0:
            ((a, b),) = self.pieces
            return [(a, self.split)] if segment == "train" else [(self.split, b)]
        k = len(self.pieces) - self.holdout_pieces
        return self.pieces[:k] if segment == "train" else self.pieces[k:]

    def _edge(self) -> int:
        return int(round(self.config.edge_seconds() / self.ts))

    def segment_slices(self) -> tuple[slice, slice]:
        """The interval spans of the training and held-out parts (their pieces lie inside)."""
        tr, ho = self._parts("train"), self._parts("holdout")
        return slice(tr[0][0], tr[-1][1]), slice(ho[0][0], ho[-1][1])

    def kept(self, segment: str) -> np.ndarray:
        """Interval indices kept after each piece's edges are dropped."""
        e = self._edge()
        return np.concatenate([np.arange(a + e, b - e) for a, b in self._parts(segment)])

    def filtered(self, x: np.ndarray, segment: str) -> np.ndarray:
        """``F`` on each piece's intervals alone, edges dropped, the pieces concatenated."""
        x = np.asarray(x, dtype=float)
        out = []
        for a, b in self._parts(segment):
            out.append(self.filter_piece(x[a:b], a))
        return np.concatenate(out, axis=0)

    def window_starts(self, length: int) -> np.ndarray:
        """First samples of the held-out simulation windows, each inside one piece."""
        return np.concatenate(
            [np.arange(a, b + 1 - length + 1, length, dtype=int) for a, b in self._parts("holdout")]
        )


def _needed_seconds(config: RegressionConfig, ts: float, nb: int) -> tuple[float, float]:
    """Usable seconds (after the edges) the training and held-out parts need."""
    per_second = 2.0 * 2.0 * noise_bandwidth(config, ts)  # independent samples per second, both joints
    return TRAIN_FACTOR * nb / per_second, MIN_HOLDOUT / per_second


def check_length(
    source: str, config: RegressionConfig, ts: float, train: float, holdout: float, nb: int
) -> None:
    """Raise DataError when the usable training or held-out time is below what ``nb`` parameters need.

    Args:
        source: the log, for the message.
        config: the filter settings.
        ts: the sample period [s].
        train: usable training time after the filter's edges [s].
        holdout: usable held-out time [s].
        nb: the number of base parameters.
    """
    need_tr, need_ho = _needed_seconds(config, ts, nb)
    edge = config.edge_seconds()
    for label, have, need in (("training", train, need_tr), ("held-out", holdout, need_ho)):
        if have < need - 0.5 * ts:
            why = f"{nb} base parameters need" if label == "training" else "the significance test needs"
            raise DataError(
                f"{source}: the {label} part has {max(have, 0.0):.3g} s of usable data after the filter's "
                f"{edge:.3g} s edges; {why} {need:.3g} s there ({need - max(have, 0.0):.3g} s "
                f"missing at a {config.cutoff:g} Hz filter): record longer, pool more segments (several logs or "
                "a 'segment' column), or change the hold-out fraction"
            )


def single_split(
    source: str, config: RegressionConfig, ts: float, intervals: int, nb: int
) -> tuple[RegressionConfig, int]:
    """The hold-out split of one continuous segment of ``intervals`` intervals: ``(config, split offset)``.

    The configured fraction when both parts then meet the length rule. Otherwise, when the
    segment's usable time (its intervals less the filter's edges at both ends of both
    parts) covers what the two parts need together, the split moves so that the held-out
    part gets what it needs plus its share of the slack (the fraction reported in the log
    and the returned config); else the refusal names the seconds missing in total, which no
    fraction can supply.

    Raises:
        DataError: the segment is too short for the two parts together.
    """
    e = int(round(config.edge_seconds() / ts))
    split = int(round(intervals * (1.0 - config.holdout)))
    need_tr, need_ho = _needed_seconds(config, ts, nb)
    train_s, hold_s = (split - 2 * e) * ts, (intervals - split - 2 * e) * ts
    if train_s >= need_tr - 0.5 * ts and hold_s >= need_ho - 0.5 * ts:
        return config, split
    usable = (intervals - 4 * e) * ts
    if usable < need_tr + need_ho - 0.5 * ts:
        raise DataError(
            f"{source}: {max(usable, 0.0):.3g} s of usable data after the filter's {config.edge_seconds():.3g} s "
            f"edges at both ends of the training and the held-out part; {nb} base parameters need "
            f"{need_tr:.3g} s of training and the significance test {need_ho:.3g} s held out "
            f"({need_tr + need_ho - max(usable, 0.0):.3g} s missing at a {config.cutoff:g} Hz filter, whatever "
            "the hold-out fraction): record longer, or pool more segments (several logs or a 'segment' column)"
        )
    hold_usable = need_ho + config.holdout * (usable - need_tr - need_ho)
    hold_intervals = int(math.ceil(hold_usable / ts - 1e-9)) + 2 * e
    fraction = min(max(hold_intervals / intervals, 0.05), 0.6)
    adapted = replace(config, holdout=fraction)
    split = int(round(intervals * (1.0 - fraction)))
    logger.info(
        "%s: hold-out fraction %.3g instead of %.3g, so that the training part (%.3g s usable, %.3g s needed) "
        "and the held-out part (%.3g s, %.3g s needed) both meet the length rule",
        source,
        fraction,
        config.holdout,
        (split - 2 * e) * ts,
        need_tr,
        (intervals - split - 2 * e) * ts,
        need_ho,
    )
    return adapted, split


def prepare_segments(
    log: MeasuredLog, regressor: MomentumRegressor, config: RegressionConfig, nb: int
) -> Prepared:
    """The regression data of a log of one or several segments (see the module docstring).

    Raises:
        DataError: the length rule (:func:`check_length`) refuses the log.
    """
    ts = log.ts
    e = int(round(config.edge_seconds() / ts))
    shortest = (2 * e + MIN_ROWS + 1) * ts  # [s] a segment's intervals are its samples - 1
    segs = runs(log.segment, log.n)
    kept_segs, left = [], []
    for i, (a, b) in enumerate(segs):
        if (b - a - 1) < 2 * e + MIN_ROWS:
            left.append(LeftOut(i, b - a, (b - a) * ts, shortest))
        else:
            kept_segs.append((a, b))
    for lo in left:
        logger.warning(
            "%s: segment %d (%d samples, %.3g s) is shorter than the filter's settling (%.3g s): left out",
            log.source,
            lo.segment,
            lo.samples,
            lo.seconds,
            lo.needed,
        )
    if not kept_segs:
        raise DataError(
            f"{log.source}: every segment is shorter than the filter's settling ({shortest:.3g} s: "
            f"{config.edge_seconds():.3g} s edges at both ends and {MIN_ROWS} intervals); the longest has "
            f"{max(b - a for a, b in segs) * ts:.3g} s"
        )
    if log.segment is None:
        n = log.n - 1
        config, split = single_split(log.source, config, ts, n, nb)
        check_length(log.source, config, ts, (split - 2 * e) * ts, (n - split - 2 * e) * ts, nb)
        return prepare(log, regressor, config)
    q = np.empty((log.n, 2))
    v = np.empty((log.n, 2))
    v_slow = np.empty((log.n, 2))
    angles = reading_angles(log, config, segs)
    for a, b in segs:
        raw = log.q[a:b]
        long_enough = b - a > SMOOTH_MIN  # a left-out segment may be too short for the smoother's padding
        q[a:b] = (
            _smooth(angles[a:b], ts, config.smooth_cutoff, config.smooth_order)
            if long_enough
            else angles[a:b]
        )
        v[a:b] = rates(q[a:b], ts)
        slow = _smooth(raw, ts, config.friction_cutoff, config.smooth_order) if long_enough else raw
        v_slow[a:b] = rates(slow, ts)
    phi = interval_balance(regressor.momentum(q, v), regressor.lagrangian_force(q, v), ts)
    pieces = [(a, b - 1) for a, b in kept_segs]  # intervals of a segment: a .. b - 2
    usable = np.array([(b - a - 2 * e) * ts for a, b in pieces])
    if len(pieces) == 1:
        (a, b), hold = pieces[0], 0
        config, offset = single_split(log.source, config, ts, b - a, nb)
        split = a + offset
        train_s, hold_s = (split - a - 2 * e) * ts, (b - split - 2 * e) * ts
    else:
        total, acc, hold = float(np.sum(usable)), 0.0, 0
        while hold < len(pieces) - 1 and acc < config.holdout * total:
            hold += 1
            acc += float(usable[-hold])
        split = pieces[-hold][0]
        train_s, hold_s = float(np.sum(usable[:-hold])), float(np.sum(usable[-hold:]))
    check_length(log.source, config, ts, train_s, hold_s, nb)
    base = Prepared(
        log=log, config=config, ts=ts, q=q, v=v, v_slow=v_slow, tau=log.tau[:-1].copy(), phi=phi, split=split
    )
    fields_ = {
        f: getattr(base, f) for f in ("log", "config", "ts", "q", "v", "v_slow", "tau", "phi", "split")
    }
    out = SegmentedPrepared(**fields_, pieces=pieces, holdout_pieces=hold, left_out=left)
    logger.info(
        "%d segments kept (%d held out), %d left out; %.3g s training, %.3g s held out after the edges",
        len(pieces),
        hold,
        len(left),
        train_s,
        hold_s,
    )
    return out
