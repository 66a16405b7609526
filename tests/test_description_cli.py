"""``python -m furuta_pin.description --rig``: a preset or a URDF file (as ``sim --rig``), with ``--gravity``."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

from furuta_pin.description.__main__ import main
from furuta_pin.description.urdf import load_description
from furuta_pin.errors import URDFError
from furuta_pin.model.dynamics import FurutaModel

sys.path.insert(0, str(Path(__file__).parent))
from urdf_family import furuta_urdf, reference_mass_matrix  # noqa: E402

#: Family members: two Z-up worlds (9.81 down -z), two Y-up and two tilted ones (gravity must be given).
SEEDS = (1, 6, 3, 10, 0, 7)


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("seed", SEEDS)
def test_a_urdf_file_is_checked_under_its_gravity_and_printed_as_written(tmp_path, capsys, seed):
    """A family URDF prints byte for byte under its own gravity; the file is unchanged; the model it names is the file's.

    Without ``--gravity`` the verdict is the loader's under the default gravity: a Y-up world is refused
    with the loader's one line (its arm axis is 90 deg from the vertical).
    """
    xml, truth = furuta_urdf(seed)
    path = tmp_path / f"family_{seed}.urdf"
    path.write_text(xml, encoding="utf-8")
    before = _digest(path)
    g = truth["gravity"]
    assert main(["--rig", str(path), "--gravity", ",".join(repr(float(v)) for v in g)]) == 0
    out = capsys.readouterr()
    assert out.out == xml + ("" if xml.endswith("\n") else "\n") and out.err == ""
    assert _digest(path) == before
    # the printed text is the one the loader checked, and it names the family's mass matrix
    assert load_description(path, gravity=g).xml == xml
    q = np.array([0.3, 0.4])
    M = FurutaModel.from_urdf_text(out.out, gravity=g).mass_matrix(q)
    M_ref = reference_mass_matrix(truth, q)
    assert np.abs(M - M_ref).max() <= 1e-9 * np.abs(M_ref).max()
    # without --gravity the verdict is the loader's under the default (0, 0, -9.81): the same text or the same line
    try:
        load_description(path)
        refused = None
    except URDFError as exc:
        refused = str(exc)
    code = main(["--rig", str(path)])
    out = capsys.readouterr()
    if refused is None:
        assert code == 0 and out.out.rstrip("\n") == xml.rstrip("\n")
    else:
        assert code == 2 and out.out == "" and out.err == f"error: {refused}\n"
    if g == (0.0, -9.81, 0.0) or abs(g[2]) < 1e-9:  # a Y-up world: its arm axis is 90 deg from -z
        assert refused is not None and "gravity" in refused
    assert _digest(path) == before


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (
            ["--rig", "no_such.urdf"],
            r"--rig: unknown rig 'no_such.urdf'; expected a URDF file or one of acosta",
        ),
        (["--rig", "acosta", "--gravity", "0,-9.81,0"], r"--gravity applies to a URDF file"),
        (["--rig", "/dev/null"], r"/dev/null: is a device; expected a regular file"),
        (["--rig", "{urdf}", "--gravity", "0,0,0"], r"--gravity must be three numbers GX,GY,GZ"),
        (["--rig", "{urdf}", "--gravity", "0,x,0"], r"--gravity must be comma-separated numbers"),
        (["--rig", "{bad}"], r"bad\.urdf: not well-formed XML"),
        (["--rig", "{urdf}", "--write-presets", "."], r"--rig conflicts with --write-presets"),
    ],
)
def test_bad_rig_input_is_one_error_line_and_exit_2(tmp_path, capsys, argv, pattern):
    """Bad ``--rig``/``--gravity`` input: exit 2, one ``error:`` line naming the file or option, nothing on stdout."""
    import re

    xml, _ = furuta_urdf(1)
    (tmp_path / "ok.urdf").write_text(xml, encoding="utf-8")
    (tmp_path / "bad.urdf").write_text("<robot>", encoding="utf-8")
    argv = [a.format(urdf=tmp_path / "ok.urdf", bad=tmp_path / "bad.urdf") for a in argv]
    assert main(argv) == 2
    out = capsys.readouterr()
    err = out.err.strip().splitlines()
    assert out.out == "" and len(err) == 1 and err[0].startswith("error:") and re.search(pattern, err[0]), err


def test_a_preset_still_prints_the_checked_in_urdf(capsys):
    """``--rig acosta`` prints the URDF written from the rig's fields, equal to the checked-in file."""
    from furuta_pin.description.urdf import preset_urdf_path

    assert main(["--rig", "acosta"]) == 0
    assert capsys.readouterr().out == preset_urdf_path("acosta").read_text(encoding="utf-8")
