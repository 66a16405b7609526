"""Sweeps: swing-up success maps, the region-of-attraction search and Monte Carlo over rig uncertainty.

All run many independent closed loops. Two ways to run one:

* ``"batched"``: :func:`furuta_pin.sim.compiled.rollout` integrates a whole chunk of
  initial states at once (exact sensors, no delay), for a controller with a compiled
  kernel (:mod:`furuta_pin.controllers.kernel`: state feedback, the textbook supervisors);
* ``"simulator"``: one :class:`furuta_pin.sim.simulator.Simulator` run per state,
  with the rig's sensors (quantisation, rate estimation), for any controller.

Execution (``scheduler``): ``"serial"`` (this process), ``"loky"`` (joblib's process pool
on this machine), ``"dask"`` (a ``dask.distributed`` cluster: a local one of ``n_jobs``
worker processes, or the scheduler at ``address``) or ``"ray"`` (the optional
``furuta_pin[ray]`` extra; a local Ray or the cluster at ``address``). All go through
``joblib.Parallel(return_as="generator")``, which the dask backend supports from
joblib 1.4.0 (:data:`JOBLIB_FLOOR`); progress is a tqdm bar.

Chunks are sized from the worker count and the work (:func:`plan_chunks`): about
:data:`TASKS_PER_WORKER` tasks per worker for load balance, and batched chunks of at
least two :data:`~furuta_pin.sim.compiled.BLOCK` s of states so that the compiled loop
runs full vectorised blocks. Inside a worker, numba runs one thread (the workers are
the parallelism; numba's own threads would oversubscribe the cores).

Errors: an exception inside a task (a controller factory that fails, a law undefined at a
state, any other exception) is reported with the state it happened at, in ``errors`` and
``status``; it is never counted as a failure of the controller (``fraction`` is over the
runs that completed). A closed loop that diverges (the state becomes non-finite or leaves
the compiled angle range) did complete: it is a failure of the controller, not an error.

Region of attraction (Acosta section 3.2.4, Fig. 6): from ``(theta*, 0, 0, 0)``
(Acosta's order; the package's ``x0 = (0, theta*, 0, 0)``) find the largest
``theta*`` a stabiliser recovers. :func:`largest_recovered` scans ``theta*``
upward on a coarse grid to the first failure and bisects between the last
success and that failure (it assumes no success beyond the first failure at
the coarse resolution, which the coarse scan makes explicit).

Monte Carlo (:func:`monte_carlo`): rigs drawn around a nominal one, each parameter
multiplied by an independent lognormal factor of mean 1 and relative standard deviation
``rel_std`` (``exp(s z - s^2 / 2)``, ``s^2 = ln(1 + rel_std^2)``, ``z ~ N(0, 1)``), always
positive; the controller is designed once on the nominal rig and run on every drawn plant.
The catch probability comes with its Wilson score interval (:func:`wilson_interval`).
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.description.rig import Rig
from furuta_pin.errors import SimulationError
from furuta_pin.model.dynamics import FurutaModel, load_model
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.simulator import DIVERGED, Plant, SimConfig, Simulator

__all__ = [
    "JOBLIB_FLOOR",
    "ADDRESS_FORM",
    "CONNECT_TIMEOUT",
    "PERTURBABLE",
    "SCHEDULERS",
    "TASKS_PER_WORKER",
    "MonteCarloResult",
    "RoAResult",
    "SchedulerUnreachableError",
    "SuccessMap",
    "TaskError",
    "check_scheduler",
    "draw_rigs",
    "is_balanced",
    "kernel_ok",
    "largest_recovered",
    "monte_carlo",
    "monte_carlo_plants",
    "plan_chunks",
    "recovers",
    "success_map",
    "wilson_interval",
]

logger = logging.getLogger(__name__)

Backend = Literal["batched", "simulator"]
Scheduler = Literal["serial", "loky", "dask", "ray"]
SCHEDULERS = ("serial", "loky", "dask", "ray")

#: The first joblib whose dask backend supports ``Parallel(return_as="generator")`` (joblib 1.4.0
#: changelog: "dask backend now supports return_as=generator and return_as=generator_unordered").
JOBLIB_FLOOR = (1, 4, 0)

#: Tasks per worker: enough for load balance, few enough that a task's overhead stays small.
TASKS_PER_WORKER = 4

#: Rig fields :func:`draw_rigs` can perturb (``pend_inertia`` scales its three moments together).
PERTURBABLE = (
    "arm_inertia",
    "arm_length",
    "pend_mass",
    "pend_com",
    "pend_inertia",
    "pend_damping",
    "torque_limit",
)


def is_balanced(t: np.ndarray, x: np.ndarray, window: float = 2.0, tol: float = 0.05) -> bool:
    """The pendulum stays within ``tol`` of an upright (any multiple of 2 pi) over the last ``window`` s."""
    last = t >= t[-1] - window - 1e-12
    e = (x[last, 1] + math.pi) % (2.0 * math.pi) - math.pi
    return bool(np.all(np.abs(e) < tol) and np.all(np.isfinite(x)))


@dataclass(frozen=True)
class TaskError:
    """A run that raised instead of finishing.

    Attributes:
        index: the run's index in the sweep.
        state: the initial state of the run (or of the drawn rig's run).
        message: what happened, with the time and the state where it did.
    """

    index: int
    state: tuple[float, float, float, float]
    message: str


@dataclass(frozen=True)
class SuccessMap:
    """Swing-up outcome over a grid of initial pendulum angles and rates.

    Attributes:
        theta: initial pendulum angles [rad], shape (A,).
        rate: initial pendulum rates [rad/s], shape (R,).
        success: balanced at the end, shape (R, A) (``False`` where the run raised).
        status: 0 the run finished, 1 it raised (see ``errors``), shape (R, A).
        errors: the runs that raised, with their states.
    """

    theta: np.ndarray
    rate: np.ndarray
    success: np.ndarray
    status: np.ndarray | None = None
    errors: tuple[TaskError, ...] = ()

    @property
    def fraction(self) -> float:
        """Share of the finished runs that ended balanced (``nan`` if none finished)."""
        done = np.ones(self.success.shape, bool) if self.status is None else self.status == 0
        return float(np.mean(self.success[done])) if done.any() else math.nan


# ------------------------------------------------------------------ execution
def plan_chunks(n_items: int, workers: int, min_chunk: int = 1) -> list[slice]:
    """Split ``n_items`` into chunks for ``workers``: ~:data:`TASKS_PER_WORKER` per worker, >= ``min_chunk`` each.

    Raises:
        SimulationError: a count below 1 (or ``n_items`` below 0).
    """
    if n_items < 0 or workers < 1 or min_chunk < 1:
        raise SimulationError(
            f"plan_chunks needs n_items >= 0, workers >= 1, min_chunk >= 1, got {n_items}, {workers}, {min_chunk}"
        )
    if n_items == 0:
        return []
    n_chunks = min(TASKS_PER_WORKER * workers, max(1, n_items // min_chunk))
    edges = np.linspace(0, n_items, n_chunks + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


@contextlib.contextmanager
def _one_numba_thread(pin: bool) -> Iterator[None]:
    """numba runs one thread inside a worker (``pin``); restored afterwards."""
    if not pin:
        yield
        return
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a core dependency
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


#: How long a sweep waits for the dask scheduler at an address before it gives up [s] (distributed's
#: own default, 30 s, spent retrying a refused connection, looks like a hang).
CONNECT_TIMEOUT = 3.0  # [s]

#: The form of a scheduler address, for the message of one that cannot be reached.
ADDRESS_FORM = "tcp://HOST:PORT of a running dask scheduler (e.g. tcp://127.0.0.1:8786)"


class SchedulerUnreachableError(SimulationError):
    """The scheduler at the given address cannot be reached (a bad address rather than a failed run)."""


def _connect(client_class: Any, address: str | None) -> Any:
    """A dask client of the scheduler at ``address``, within :data:`CONNECT_TIMEOUT`.

    Raises:
        SchedulerUnreachableError: no scheduler answers there in time, or the address is malformed; one
            line naming the address and the expected form.
    """
    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # distributed logs each retry and the traceback of the last one
    try:
        return client_class(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if len(reason) > 160:
            reason = reason[:157] + "..."
        raise SchedulerUnreachableError(
            f"dask scheduler address {address!r}: no scheduler reached within {CONNECT_TIMEOUT:g} s "
            f"({reason}); expected {ADDRESS_FORM}"
        ) from None
    finally:
        quiet.setLevel(level)


def check_scheduler(scheduler: Scheduler, address: str | None) -> None:
    """Connect to the dask scheduler at ``address`` and disconnect: a bad address fails before any work.

    Nothing to check for another scheduler or without an address (a local cluster is started).

    Raises:
        SchedulerUnreachableError: see :func:`_connect`.
        SimulationError: dask.distributed is not installed.
    """
    if scheduler != "dask" or address is None:
        return
    try:
        from distributed import Client
    except ImportError:
        raise SimulationError(
            "scheduler 'dask' needs dask.distributed: pip install 'furuta_pin[dask]'"
        ) from None
    _connect(Client, address).close()


@contextlib.contextmanager
def executor(scheduler: Scheduler, n_jobs: int = 2, address: str | None = None) -> Iterator[int]:
    """The joblib backend of ``scheduler`` for the block; yields the number of workers.

    Raises:
        SimulationError: an unknown scheduler, a missing optional package, or an address for a
            scheduler that takes none.
    """
    import joblib

    if scheduler not in SCHEDULERS:
        raise SimulationError(f"sweep scheduler must be one of {', '.join(SCHEDULERS)}, got {scheduler!r}")
    if address is not None and scheduler not in ("dask", "ray"):
        raise SimulationError(f"a scheduler address needs scheduler 'dask' or 'ray', got {scheduler!r}")
    if scheduler == "serial":
        with joblib.parallel_config(backend="sequential"):
            yield 1
        return
    if scheduler == "loky":
        workers = int(joblib.effective_n_jobs(n_jobs))
        with joblib.parallel_config(backend="loky", n_jobs=workers):
            yield workers
        return
    if scheduler == "dask":
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SimulationError(
                "scheduler 'dask' needs dask.distributed: pip install 'furuta_pin[dask]'"
            ) from None
        cluster = None
        if address is None:
            cluster = LocalCluster(  # type: ignore[no-untyped-call]  # distributed is untyped
                n_workers=max(1, int(joblib.effective_n_jobs(n_jobs))),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
        try:
            client = Client(cluster) if cluster is not None else _connect(Client, address)  # type: ignore[no-untyped-call]  # distributed is untyped
            with client:
                workers = max(1, sum(client.nthreads().values()))
                with joblib.parallel_config(backend="dask", n_jobs=-1):
                    yield workers
        finally:
            if cluster is not None:
                cluster.close()
        return
    try:
        import ray  # type: ignore[import-not-found, unused-ignore]  # optional, may be absent
        from ray.util.joblib import register_ray  # type: ignore[import-not-found, unused-ignore]  # optional
    except ImportError:
        raise SimulationError("scheduler 'ray' needs ray: pip install 'furuta_pin[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, num_cpus=None if address else max(1, n_jobs), log_to_driver=False)
    register_ray()
    try:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
        with joblib.parallel_config(backend="ray", n_jobs=-1):
            yield workers
    finally:
        if started:
            ray.shutdown()


def _parallel_map(
    fn: Callable[..., Outcome], chunks: Sequence[tuple[Any, ...]], progress: bool, desc: str, total: int
) -> list[Outcome]:
    """``fn(*args)`` for every chunk under the active joblib backend, in order, with a tqdm bar."""
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    out: list[Outcome] = []
    with tqdm(total=total, desc=desc, disable=not progress) as bar:
        for part in Parallel(return_as="generator")(delayed(fn)(*args) for args in chunks):
            out.append(part)
            bar.update(len(part[0]))
    return out


# ------------------------------------------------------------------ tasks
Outcome = tuple[np.ndarray, np.ndarray, list[str]]  # (balanced, status, messages) of a chunk


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _simulate_chunk(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    X0: np.ndarray,
    config: SimConfig,
    sensors: SensorConfig,
    window: float,
    pin: bool,
) -> Outcome:
    ok, status, msgs = np.zeros(len(X0), bool), np.zeros(len(X0), np.int8), [""] * len(X0)
    with _one_numba_thread(pin):
        for i, x0 in enumerate(X0):
            try:
                log = Simulator(model, factory(model), config, sensors).run(x0)
            except SimulationError as exc:
                if not str(exc).startswith(DIVERGED):
                    status[i], msgs[i] = 1, _describe(exc)
                continue  # a diverged loop is a failure (ok stays False), not an error
            except Exception as exc:  # noqa: BLE001 - reported with its state, never a controller failure
                status[i], msgs[i] = 1, _describe(exc)
                continue
            ok[i] = is_balanced(log.t, log.x, window)
    return ok, status, msgs


def _batched_chunk(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    X0: np.ndarray,
    config: SimConfig,
    window: float,
    pin: bool,
) -> Outcome:
    from furuta_pin.sim.compiled import dynamics_for, policy_from_controller, rollout

    n = len(X0)
    with _one_numba_thread(pin):
        try:
            kernel = policy_from_controller(factory(model))
            res = rollout(
                dynamics_for(model),
                kernel,
                X0,
                ts=config.ts,
                duration=config.duration,
                substep=config.substep,
                saturation=config.saturation,
                record_every=max(1, int(round(0.1 / config.ts))),
                on_error="report",
            )
        except Exception as exc:  # noqa: BLE001 - the whole chunk could not run: reported per state
            return np.zeros(n, bool), np.ones(n, np.int8), [_describe(exc)] * n
    from furuta_pin.sim.compiled import STATUS_TORQUE

    status = (res.status == STATUS_TORQUE).astype(np.int8)  # a diverged state is a failure, not an error
    ok = np.array([res.status[i] == 0 and is_balanced(res.t, res.x[i], window) for i in range(n)])
    msgs = [res.error_message(i) if status[i] else "" for i in range(n)]
    return ok, status, msgs


def kernel_ok(factory: Callable[[FurutaModel], Controller], model: FurutaModel) -> bool:
    """Whether ``factory(model)`` has a compiled kernel (so the ``"batched"`` backend can run it)."""
    from furuta_pin.controllers.kernel import kernel_of

    return kernel_of(factory(model)) is not None


def _min_chunk(backend: Backend) -> int:
    from furuta_pin.sim.compiled import BLOCK

    return 2 * BLOCK if backend == "batched" else 1


def _run_many(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    X0: np.ndarray,
    config: SimConfig,
    sensors: SensorConfig,
    backend: Backend,
    n_jobs: int,
    window: float,
    progress: bool,
    desc: str,
    scheduler: Scheduler | None = None,
    address: str | None = None,
) -> tuple[np.ndarray, np.ndarray, tuple[TaskError, ...]]:
    if backend not in ("batched", "simulator"):
        raise SimulationError(f"sweep backend must be 'batched' or 'simulator', got {backend!r}")
    if scheduler is None:
        scheduler = "serial" if n_jobs == 1 else "loky"
    with executor(scheduler, n_jobs, address) as workers:
        chunks = plan_chunks(len(X0), workers, _min_chunk(backend))
        pin = scheduler != "serial"
        if backend == "batched":
            args: list[tuple[Any, ...]] = [(model, factory, X0[c], config, window, pin) for c in chunks]
            parts = _parallel_map(_batched_chunk, args, progress, desc, len(X0))
        else:
            args = [(model, factory, X0[c], config, sensors, window, pin) for c in chunks]
            parts = _parallel_map(_simulate_chunk, args, progress, desc, len(X0))
    ok = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, bool)
    status = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0, np.int8)
    msgs = [m for p in parts for m in p[2]]
    errors = tuple(
        TaskError(i, tuple(float(v) for v in X0[i]), msgs[i])  # type: ignore[arg-type]  # a state has 4 entries
        for i in np.flatnonzero(status)
    )
    for e in errors[:3]:
        logger.warning("run %d from x0 = %s raised: %s", e.index, list(e.state), e.message)
    if len(errors) > 3:
        logger.warning("... %d runs raised in all (not counted as controller failures)", len(errors))
    return ok, status, errors


# ------------------------------------------------------------------ success map
def success_map(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    theta: Sequence[float] | np.ndarray,
    rate: Sequence[float] | np.ndarray,
    config: SimConfig,
    sensors: SensorConfig | None = None,
    backend: Backend = "batched",
    n_jobs: int = 2,
    window: float = 2.0,
    progress: bool = True,
    scheduler: Scheduler | None = None,
    address: str | None = None,
) -> SuccessMap:
    """Swing-up success over initial states ``(0, theta, 0, rate)``.

    Args:
        model: the plant.
        factory: builds a fresh controller for a run (picklable for the process schedulers).
        theta: initial pendulum angles [rad].
        rate: initial pendulum rates [rad/s].
        config: timing and saturation of every run.
        sensors: measurement chain (``"simulator"`` backend only).
        backend: ``"batched"`` (compiled, exact sensors) or ``"simulator"``.
        n_jobs: workers (of the local pool or the local dask cluster).
        window: the balanced test looks at the last ``window`` seconds.
        progress: show a tqdm bar.
        scheduler: ``"serial"``, ``"loky"``, ``"dask"`` or ``"ray"`` (default: serial for
            ``n_jobs == 1``, else loky).
        address: the dask or Ray scheduler to connect to (default: start a local one).
    """
    th, rt = np.asarray(theta, float), np.asarray(rate, float)
    TT, RR = np.meshgrid(th, rt)
    X0 = np.column_stack([np.zeros(TT.size), TT.ravel(), np.zeros(TT.size), RR.ravel()])
    ok, status, errors = _run_many(
        model,
        factory,
        X0,
        config,
        sensors or SensorConfig.exact(),
        backend,
        n_jobs,
        window,
        progress,
        "success map",
        scheduler,
        address,
    )
    return SuccessMap(
        theta=th, rate=rt, success=ok.reshape(TT.shape), status=status.reshape(TT.shape), errors=errors
    )


# ------------------------------------------------------------------ region of attraction
@dataclass(frozen=True)
class RoAResult:
    """The largest recovered initial pendulum angle and the scan behind it.

    Attributes:
        theta_star: largest recovered ``theta*`` [rad] (0 if even the smallest failed).
        first_failure: smallest failing ``theta*`` found [rad] (``None`` if none up to the scan's end).
        scanned: the coarse ``theta*`` values [rad].
        outcomes: their outcomes.
        errors: runs that raised (they stop the scan: the boundary would be unknown).
    """

    theta_star: float
    first_failure: float | None
    scanned: np.ndarray
    outcomes: np.ndarray
    errors: tuple[TaskError, ...] = ()


def recovers(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    thetas: Sequence[float] | np.ndarray,
    config: SimConfig,
    sensors: SensorConfig | None = None,
    backend: Backend = "simulator",
    n_jobs: int = 2,
    window: float = 1.0,
    progress: bool = True,
    scheduler: Scheduler | None = None,
    address: str | None = None,
) -> np.ndarray:
    """Whether the stabiliser balances from each ``(0, theta*, 0, 0)``.

    Raises:
        SimulationError: a run raised (the message names its state); it is not a failure to recover.
    """
    th = np.asarray(thetas, float)
    X0 = np.column_stack([np.zeros(th.size), th, np.zeros(th.size), np.zeros(th.size)])
    ok, _, errors = _run_many(
        model,
        factory,
        X0,
        config,
        sensors or SensorConfig.exact(),
        backend,
        n_jobs,
        window,
        progress,
        "RoA",
        scheduler,
        address,
    )
    if errors:
        e = errors[0]
        raise SimulationError(f"RoA run from x0 = {list(e.state)} raised ({len(errors)} in all): {e.message}")
    return ok


def largest_recovered(
    model: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    config: SimConfig,
    sensors: SensorConfig | None = None,
    backend: Backend = "simulator",
    coarse: float = 0.05,
    upper: float = math.pi - 0.05,
    tol: float = 2e-3,
    n_jobs: int = 2,
    progress: bool = True,
    scheduler: Scheduler | None = None,
    address: str | None = None,
) -> RoAResult:
    """Coarse scan then bisection for the largest ``theta*`` recovered from ``(0, theta*, 0, 0)``.

    Raises:
        SimulationError: bad scan settings, or a run raised (named with its state).
    """
    if not (0 < coarse < upper and tol > 0):
        raise SimulationError(f"RoA scan needs 0 < coarse < upper and tol > 0, got {coarse}, {upper}, {tol}")
    grid = np.arange(coarse, upper + 1e-12, coarse)
    ok = recovers(
        model,
        factory,
        grid,
        config,
        sensors,
        backend,
        n_jobs,
        progress=progress,
        scheduler=scheduler,
        address=address,
    )
    if ok.all():
        return RoAResult(float(grid[-1]), None, grid, ok)
    k = int(np.argmin(ok))
    lo, hi = (float(grid[k - 1]) if k > 0 else 0.0), float(grid[k])
    while hi - lo > tol:
        mids = np.linspace(lo, hi, 4)[1:-1]  # two probes per round, one per worker
        res = recovers(
            model,
            factory,
            mids,
            config,
            sensors,
            backend,
            n_jobs,
            progress=False,
            scheduler=scheduler,
            address=address,
        )
        if res[0] and res[1]:
            lo = float(mids[1])
        elif res[0]:
            lo, hi = float(mids[0]), float(mids[1])
        else:
            hi = float(mids[0])
    return RoAResult(lo, hi, grid, ok)


# ------------------------------------------------------------------ Monte Carlo
def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927).

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = successes / n`` and
    ``z`` the two-sided normal quantile of ``confidence``.

    Raises:
        SimulationError: ``n < 1``, ``successes`` outside ``[0, n]`` or ``confidence`` outside (0, 1).
    """
    from statistics import NormalDist

    if n < 1 or not 0 <= successes <= n or not 0 < confidence < 1:
        raise SimulationError(
            f"Wilson interval needs n >= 1, 0 <= successes <= n, 0 < confidence < 1; got {successes}, {n}, {confidence}"
        )
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def draw_rigs(rig: Rig, rel_std: dict[str, float], n: int, seed: int = 0) -> tuple[list[Rig], np.ndarray]:
    """``n`` rigs around ``rig``, and their multiplicative factors (n, len(rel_std)) (see the module docstring).

    Raises:
        SimulationError: an unknown field (the message lists :data:`PERTURBABLE`), a relative
            standard deviation that is not a finite number >= 0, or ``n < 1``.
    """
    if n < 1:
        raise SimulationError(f"Monte Carlo needs at least 1 sample, got {n}")
    for name, rel in rel_std.items():
        if name not in PERTURBABLE:
            raise SimulationError(f"cannot perturb rig field {name!r}; perturbable: {', '.join(PERTURBABLE)}")
        if not (isinstance(rel, (int, float)) and math.isfinite(rel) and rel >= 0):
            raise SimulationError(f"relative std of {name!r} must be a finite number >= 0, got {rel!r}")
    rng = np.random.default_rng(seed)
    names = list(rel_std)
    s = np.sqrt(np.log1p(np.square([rel_std[k] for k in names])))
    factors = np.exp(s * rng.standard_normal((n, len(names))) - s * s / 2.0)
    rigs = []
    for row in factors:
        changes: dict[str, object] = {}
        for name, f in zip(names, row):
            value = getattr(rig, name)
            changes[name] = (
                tuple(float(v) * float(f) for v in value)
                if isinstance(value, tuple)
                else float(value) * float(f)
            )
        rigs.append(rig.replace(**changes))
    return rigs, factors


@dataclass(frozen=True)
class MonteCarloResult:
    """Catch probability over drawn rigs.

    Attributes:
        names: the perturbed fields.
        factors: the multiplicative factor of each field per sample, (n, len(names)); the drawn
            values themselves when ``quantity`` is ``"value"`` (:func:`monte_carlo_plants`).
        caught: balanced at the end per sample, (n,) (``False`` where the run raised).
        status: 0 the run finished, 1 it raised, (n,).
        errors: the runs that raised (``state`` is the initial state), with their messages.
        confidence: of the interval.
        quantity: ``"factor"`` or ``"value"``: what ``factors`` holds.
    """

    names: tuple[str, ...]
    factors: np.ndarray
    caught: np.ndarray
    status: np.ndarray
    errors: tuple[TaskError, ...] = ()
    confidence: float = 0.95
    quantity: str = "factor"
    probability: float = field(init=False)
    interval: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        done = self.status == 0
        k, n = int(np.sum(self.caught[done])), int(np.sum(done))
        object.__setattr__(self, "probability", k / n if n else math.nan)
        object.__setattr__(
            self, "interval", wilson_interval(k, n, self.confidence) if n else (math.nan, math.nan)
        )


def _rig_plant(rig: Rig) -> Plant:
    """The plant of a drawn rig: its rigid-body model (a picklable builder of :func:`monte_carlo`)."""
    return Plant(load_model(rig))


def monte_carlo(
    rig: Rig,
    factory: Callable[[FurutaModel], Controller],
    rel_std: dict[str, float],
    n: int,
    x0: Sequence[float],
    config: SimConfig,
    sensors: SensorConfig | None = None,
    seed: int = 0,
    n_jobs: int = 2,
    window: float = 2.0,
    progress: bool = True,
    scheduler: Scheduler | None = None,
    address: str | None = None,
    confidence: float = 0.95,
) -> MonteCarloResult:
    """The catch probability of ``factory``'s controller (designed on ``rig``) over ``n`` drawn rigs.

    Each drawn rig runs one :class:`Simulator` from ``x0`` (the compiled engine where it applies).

    Raises:
        SimulationError: bad draws (see :func:`draw_rigs`) or execution settings.
    """
    rigs, factors = draw_rigs(rig, rel_std, n, seed)
    builders = [functools.partial(_rig_plant, r) for r in rigs]
    return monte_carlo_plants(
        load_model(rig), factory, builders, tuple(rel_std), factors, x0, config, sensors,
        n_jobs=n_jobs, window=window, progress=progress, scheduler=scheduler, address=address,
        confidence=confidence, quantity="factor",
    )  # fmt: skip


def _plants_chunk(
    nominal: FurutaModel,
    builders: list[Callable[[], Plant]],
    factory: Callable[[FurutaModel], Controller],
    x0: np.ndarray,
    config: SimConfig,
    sensors: SensorConfig,
    window: float,
    pin: bool,
) -> Outcome:
    n = len(builders)
    ok, status, msgs = np.zeros(n, bool), np.zeros(n, np.int8), [""] * n
    with _one_numba_thread(pin):
        try:
            ctl = factory(nominal)  # designed once, on the nominal model
        except Exception as exc:  # noqa: BLE001 - reported for every sample of the chunk
            return ok, np.ones(n, np.int8), [_describe(exc)] * n
        for i, build in enumerate(builders):
            try:
                log = Simulator(build(), ctl, config, sensors).run(x0)
            except SimulationError as exc:
                if not str(exc).startswith(DIVERGED):
                    status[i], msgs[i] = 1, _describe(exc)
                continue  # a diverged loop is a failure (caught stays False), not an error
            except Exception as exc:  # noqa: BLE001 - reported with its state and draw
                status[i], msgs[i] = 1, _describe(exc)
                continue
            ok[i] = is_balanced(log.t, log.x, window)
    return ok, status, msgs


def monte_carlo_plants(
    nominal: FurutaModel,
    factory: Callable[[FurutaModel], Controller],
    builders: Sequence[Callable[[], Plant]],
    names: Sequence[str],
    values: np.ndarray,
    x0: Sequence[float],
    config: SimConfig,
    sensors: SensorConfig | None = None,
    n_jobs: int = 2,
    window: float = 2.0,
    progress: bool = True,
    scheduler: Scheduler | None = None,
    address: str | None = None,
    confidence: float = 0.95,
    quantity: str = "value",
) -> MonteCarloResult:
    """The catch probability of ``factory``'s controller (designed on ``nominal``) over drawn plants.

    Each builder (a picklable zero-argument callable, run in the worker) returns one drawn
    :class:`Plant`; ``names`` and ``values`` (n, len(names)) describe the draws (``quantity``:
    ``"value"`` drawn values, ``"factor"`` multiplicative factors) and are reported as the
    result's ``factors``.

    Raises:
        SimulationError: no builders, ``values`` of the wrong shape, or bad execution settings.
    """
    n = len(builders)
    vals = np.asarray(values, dtype=float)
    if n < 1 or vals.shape != (n, len(names)):
        raise SimulationError(
            f"Monte Carlo needs >= 1 drawn plant and values of shape ({n}, {len(names)}), got {vals.shape}"
        )
    x = np.asarray(x0, dtype=float).reshape(4)
    sens = sensors or SensorConfig.exact()
    if scheduler is None:
        scheduler = "serial" if n_jobs == 1 else "loky"
    with executor(scheduler, n_jobs, address) as workers:
        chunks = plan_chunks(n, workers)
        args = [
            (nominal, list(builders[c]), factory, x, config, sens, window, scheduler != "serial")
            for c in chunks
        ]
        parts = _parallel_map(_plants_chunk, args, progress, "Monte Carlo", n)
    caught = np.concatenate([p[0] for p in parts])
    status = np.concatenate([p[1] for p in parts])
    msgs = [m for p in parts for m in p[2]]
    label, digits = ("rig factors", 6) if quantity == "factor" else ("draw", 10)
    errors = tuple(
        TaskError(
            int(i),
            tuple(float(v) for v in x),  # type: ignore[arg-type]  # a state has 4 entries
            f"{label} {dict(zip(names, vals[i].round(digits).tolist()))}: {msgs[i]}",
        )
        for i in np.flatnonzero(status)
    )
    return MonteCarloResult(tuple(names), vals, caught, status, errors, confidence, quantity=quantity)
