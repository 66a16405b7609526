"""numba is imported on the first compiled use, not by ``import furuta_pin`` (lazy kernels, :mod:`furuta_pin.jit`)."""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.jit import LazyKernel, compiled, has_numba

ROOT = Path(__file__).resolve().parent.parent

_PROBE = """
import json, sys
{imports}
before = 'numba' in sys.modules
{use}
print(json.dumps({{"before": before, "after": 'numba' in sys.modules}}))
"""


def _probe(imports: str, use: str = "pass") -> dict[str, bool]:
    """Import ``imports`` in a fresh interpreter (this checkout first on the path) and report numba's presence."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE.format(imports=imports, use=use)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
        check=True,
    )
    result: dict[str, bool] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


@pytest.mark.parametrize(
    "imports",
    [
        "import furuta_pin",
        "import furuta_pin.identify",
        "import furuta_pin.identify.pipeline, furuta_pin.identify.__main__",
        "import furuta_pin.model.friction, furuta_pin.plant.friction",
    ],
)
def test_import_does_not_import_numba(imports):
    """Importing the package, the identification and the friction laws leaves ``numba`` out of ``sys.modules``."""
    assert _probe(imports) == {"before": False, "after": False}


@pytest.mark.skipif(not has_numba(), reason="numba is not installed")
def test_first_compiled_call_imports_numba_and_gives_the_python_law():
    """The first call of a friction law imports numba; its value is the law's plain-Python value to the bit.

    (2.29) at ``v = 0.3``: ``g = tau_c + (tau_s - tau_c) exp(-(v / v_s)^2)``, computed here by hand as well.
    """
    use = (
        "from furuta_pin.model.friction import stribeck_level\n"
        "import math\n"
        "g = stribeck_level(0.2, 0.5, 0.1, 0.3)\n"
        "assert g == stribeck_level.py_func(0.2, 0.5, 0.1, 0.3), g\n"
        "assert abs(g - (0.2 + 0.3 * math.exp(-9.0))) <= 1e-16, g"
    )
    assert _probe("import furuta_pin", use) == {"before": False, "after": True}


@pytest.mark.skipif(not has_numba(), reason="numba is not installed")
def test_a_lazy_kernel_pickles_by_reference_and_compiles_to_the_same_numbers():
    """A lazy kernel survives pickling (a sweep worker) as the same object; compiled and Python values agree."""
    from furuta_pin.model.friction import lugre_z_step

    assert isinstance(lugre_z_step, LazyKernel)
    assert pickle.loads(pickle.dumps(lugre_z_step)) is lugre_z_step
    args = (1e5, 0.3, 1e-4, 0.7, 1e-3)
    z = lugre_z_step(*args)
    assert z == lugre_z_step.py_func(*args) and compiled(lugre_z_step)(*args) == z
    # the exact update of (2.28) for a held v: z(h) = z e^{-a h} + v h phi(a h), a = sigma0 |v| / g
    a = 1e5 * 0.7 / 0.3
    expected = 1e-4 * math.exp(-a * 1e-3) + 0.7 * 1e-3 * (1.0 - math.exp(-a * 1e-3)) / (a * 1e-3)
    assert z == pytest.approx(expected, rel=1e-12)
    plain = np.float64(2.0)
    assert compiled(abs) is abs and compiled(plain) is plain  # not lazy: itself
