"""The Gymnasium environment: its step is the simulator's sample, Gymnasium's checker, seeds, errors, the example."""

import re
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import furuta_pin.envs as fe  # noqa: E402
from furuta_pin.errors import RigError  # noqa: E402
from furuta_pin.sim.scenario import Scenario, build, plant_components  # noqa: E402
from furuta_pin.sim.simulator import Plant, Simulator  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


class _Replay:
    """A controller that plays back the environment's torques, one per sample."""

    name = mode = "replay"

    def __init__(self, torques):
        self.torques = torques

    def reset(self):
        self.k = 0

    def __call__(self, t, x):
        k, self.k = self.k, self.k + 1
        return self.torques[k] if k < len(self.torques) else 0.0


@pytest.mark.parametrize(("rig", "delay"), [("hernandez_guzman", 0), ("acosta", 2), ("qube_servo2", 1)])
def test_env_step_is_the_simulators_sample(rig, delay):
    """The same actions give the same true states in the env and in a Simulator run (encoders, delay, LuGre), to 1e-12."""
    env = fe.FurutaEnv(rig, delay=delay)
    _, info = env.reset(seed=3)
    x0 = info["x"]
    actions = np.random.default_rng(1).uniform(-1, 1, 150).astype(np.float32)
    X = [x0]
    for a in actions:
        X.append(env.step(np.array([a]))[4]["x"])
    sc = Scenario(rig=rig, duration=len(actions) * env.config.ts, delay=delay)
    model, _, cfg, sensors = build(sc)
    log = Simulator(
        Plant(model, plant_components(sc, model)), _Replay([env.torque(a) for a in actions]), cfg, sensors
    ).run(x0)
    assert np.max(np.abs(log.x - np.array(X))) <= 1e-12
    assert np.max(np.abs(np.array(X)[1:] - x0)) > 1e-3  # the actions moved the rig


def test_check_env_passes():
    """Gymnasium's own env_checker accepts the registered environment."""
    from gymnasium.utils.env_checker import check_env

    env = gym.make(fe.ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 1000


def test_random_rollouts_are_deterministic_under_a_seed():
    """Two seeded random-policy episodes (noise on) give identical observations and rewards; another seed differs."""

    def episode(seed):
        env = gym.make(fe.ENV_ID, noise=1e-3)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(50):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
        return np.concatenate(out)

    a, b, c = episode(7), episode(7), episode(8)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-6


def test_unknown_rig_raises_the_rig_error():
    """gymnasium.make with an unknown rig raises the package's RigError naming the valid presets."""
    with pytest.raises(RigError, match="hernandez_guzman"):
        gym.make(fe.ENV_ID, rig="no_such_rig")


def test_reward_termination_and_truncation():
    """Upright at rest scores 1 - 0.01 a^2; the balance task terminates past 0.5 rad; TimeLimit truncates."""
    env = gym.make(fe.ENV_ID, task="balance", max_episode_steps=5)
    env.reset(seed=0, options={"x0": (0.0, 0.0, 0.0, 0.0)})
    _, r, term, trunc, _ = env.step(np.array([0.0], np.float32))
    assert r == pytest.approx(1.0, abs=1e-6) and not term and not trunc
    env.reset(seed=0, options={"x0": (0.0, 0.45, 0.0, 3.0)})
    terms = [env.step(np.array([0.0], np.float32))[2] for _ in range(3)]
    assert terms[-1] is True
    env.reset(seed=0, options={"x0": (0.0, 0.0, 0.0, 0.0)})
    truncs = [env.step(np.array([0.0], np.float32))[3] for _ in range(5)]
    assert truncs == [False] * 4 + [True]


def test_vector_env_equals_single_envs():
    """The batched vector env's true states equal independent single envs driven by the same actions, to 1e-10."""
    n = 3
    venv = fe.FurutaVectorEnv(n, rig="hernandez_guzman", quantise=False)
    venv.reset(seed=5)
    singles = [fe.FurutaEnv("hernandez_guzman", quantise=False, friction=False) for _ in range(n)]
    for i, e in enumerate(singles):
        e.reset(seed=5 + i)
    rng = np.random.default_rng(2)
    for _ in range(40):
        a = rng.uniform(-1, 1, n)
        *_, info = venv.step(a)
        xs = np.array([e.step(np.array([a[i]]))[4]["x"] for i, e in enumerate(singles)])
        assert np.max(np.abs(info["x"] - xs)) < 1e-10


def _docs_example() -> str:
    text = (ROOT / "docs" / "optimal_control.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    example = [b for b in blocks if "random search" in b]
    assert len(example) == 1
    return example[0]


def test_docs_random_search_example_balances():
    """The docs' random-search policy keeps all 16 fresh starts up for 3 s and ends each within 0.1 rad of upright."""
    scope: dict[str, object] = {}
    exec(compile(_docs_example(), "docs/optimal_control.md", "exec"), scope)  # noqa: S102
    assert np.all(scope["upright"]) and len(scope["upright"]) == 16
    assert np.all(np.abs(scope["final_errors"]) < 0.1)
    assert 0.9 * 300 < float(scope["best_return"]) <= 300
