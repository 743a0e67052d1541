"""A checkpoint is validated field by field before a resume uses it (issue 14).

Each test edits a real checkpoint (a tiny GA: population 4, 2 generations, 20 s of UDDS) and
checks that ``evride optimize --resume DIR`` refuses it with exit 2 and one line on stderr
naming the field, its value and what is allowed.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from evride.cli import main
from evride.optimize import CHECKPOINT_NAME, optimize_controller
from evride.optimize.checkpoint import Checkpoint

ARGS = ["optimize", "--cycle", "udds", "--duration", "20", "--generations", "2",
        "--population", "4", "--seed", "2", "--quiet"]


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ga") / "run"
    assert main([*ARGS, "--out", str(out)]) == 0
    assert (out / CHECKPOINT_NAME).is_file()
    return out


@pytest.fixture()
def copy(made: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(made, dst)
    return dst


def _edit(folder: Path, change: Callable[[dict[str, Any]], None]) -> None:
    path = folder / CHECKPOINT_NAME
    obj = json.loads(path.read_text())
    change(obj)
    path.write_text(json.dumps(obj))


def _resume_error(folder: Path, capsys: pytest.CaptureFixture[str]) -> str:
    capsys.readouterr()
    assert main([*ARGS, "--resume", str(folder)]) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert "Traceback" not in cap.err
    # --resume OUT continues in the work folder OUT.checkpoint (a copy of a finished OUT;
    # evride.io.resumable_folder), so the message names the checkpoint there.
    work = folder.with_name(folder.name + ".checkpoint")
    assert f"checkpoint {str(work / CHECKPOINT_NAME)!r}" in lines[0], lines[0]
    return lines[0]


def test_unedited_checkpoint_resumes(made: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ck = Checkpoint.load(made)
    assert ck.generation == len(ck.history) == 2
    assert ck.X.shape == (4, ck.X.shape[1])
    capsys.readouterr()
    assert main([*ARGS, "--resume", str(made)]) == 0


def test_wrong_shaped_population(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["population"].__setitem__(
        "X", [row[:-1] for row in o["population"]["X"]]))
    err = _resume_error(copy, capsys)
    assert "field population.X = <shape (4, " in err and "must be of shape (n, " in err


def test_ragged_population(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["population"]["X"][0].pop())
    err = _resume_error(copy, capsys)
    assert "field population.X =" in err and "must be a (n, n_genes) list" in err


def test_non_finite_population(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["population"]["X"][1].__setitem__(0, None))
    err = _resume_error(copy, capsys)
    assert "field population.X =" in err and "not finite" in err


def test_gene_outside_bounds(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["population"]["X"][2].__setitem__(0, 1e9))
    err = _resume_error(copy, capsys)
    assert "field population.X[2][0] = 1000000000.0 must be inside the gene bounds" in err


def test_J_of_other_length(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["population"]["F"].pop())
    err = _resume_error(copy, capsys)
    assert "field population.F = <3 values> must be a list of 4 finite numbers" in err


def test_malformed_rng_state(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["rng_state"]["state"].pop("inc"))
    err = _resume_error(copy, capsys)
    assert "field rng_state.state = " in err and "must be an object with the keys" in err


def test_rng_state_of_unknown_generator(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["rng_state"].__setitem__("bit_generator", "Mersenne"))
    err = _resume_error(copy, capsys)
    assert "field rng_state.bit_generator = 'Mersenne' must be a numpy bit-generator" in err


def test_rng_state_with_wrong_type(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o["rng_state"]["state"].__setitem__("state", "12"))
    err = _resume_error(copy, capsys)
    assert "field rng_state.state.state = '12' must be an integer >= 0" in err


def test_negative_generation(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o.__setitem__("generation", -5))
    err = _resume_error(copy, capsys)
    assert "field generation = -5 must be an integer >= 0" in err


def test_generation_inconsistent_with_history(copy: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o.__setitem__("generation", 7))
    err = _resume_error(copy, capsys)
    assert "field history = <list of 2> must be a list of 7 objects" in err


def test_non_integer_generation(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o.__setitem__("generation", 1.5))
    err = _resume_error(copy, capsys)
    assert "field generation = 1.5 must be an integer >= 0" in err


def test_truncated_file(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = copy / CHECKPOINT_NAME
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    err = _resume_error(copy, capsys)
    assert "is not a readable checkpoint (invalid JSON: truncated or corrupted?)" in err


def test_bad_fingerprint(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o.__setitem__("fingerprint", "abc"))
    err = _resume_error(copy, capsys)
    assert "field fingerprint = 'abc' must be a 64-digit hex string" in err


def test_missing_field(copy: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _edit(copy, lambda o: o.pop("n_evals"))
    err = _resume_error(copy, capsys)
    assert "field n_evals = <missing> must be an integer >= 0" in err


def test_api_raises_the_same_error(copy: Path) -> None:
    """The Python API refuses the same checkpoint (a DataError, i.e. a ValueError)."""
    from evride import cycles
    from evride.errors import DataError
    from evride.optimize import StudyEvaluator
    from evride.params import get_parameter_set

    _edit(copy, lambda o: o.__setitem__("generation", -5))
    ev = StudyEvaluator(cycles.load("udds").head(20.0), get_parameter_set("paper"), seed=1)
    with pytest.raises(DataError, match="field generation = -5"):
        optimize_controller(ev, ev.params, seed=2, progress=False, generations=2, population=4,
                            resume=copy)
