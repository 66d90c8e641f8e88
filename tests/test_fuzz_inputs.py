"""A fuzz test of the input files (issue 23): scenario files (through ``ppc-mujoco validate``),
sweep files (loaded and estimated as ``ppc-mujoco sweep`` does before its first run) and a
sweep's rows and provenance (read and verified as ``--resume`` does), each a valid file
mutated by hypothesis: values replaced by hostile ones (huge, tiny, non-finite, of the wrong
type, aliases, deep nesting), lines dropped, repeated or cut, bytes flipped, the file cut
short. Each must either be accepted or refused with the package's own error (exit 2, one
``ppc-mujoco: error: FILE: ...`` line per problem), never a traceback, and none may take
more than ``SLOW`` seconds.

The budget: ``PPC_MUJOCO_FUZZ_EXAMPLES`` cases per file kind (default 150: a few tens of
seconds in all on a quiet machine). The number of cases run and the slowest one are
printed (``pytest -s``) and kept in ``FUZZ_REPORT``. The cases are the same each time
(derandomized); ``PPC_MUJOCO_FUZZ_RANDOM=1`` draws new ones.
"""

from __future__ import annotations

import io
import os
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ppc_mujoco import cli
from ppc_mujoco.apps import estimate
from ppc_mujoco.apps.sweep import _resume, load_sweep, provenance, run_sweep
from ppc_mujoco.apps.sweep_files import SweepPaths
from ppc_mujoco.errors import PpcError

from .conftest import ROOT, SCENARIOS

EXAMPLES = int(os.environ.get("PPC_MUJOCO_FUZZ_EXAMPLES", "150"))
SLOW = 10.0  # [s] the most one case may take (under load; a case takes well under 1 s on a quiet machine)
FUZZ_REPORT: dict[str, tuple[int, float]] = {}

HOSTILE = ["1.0e+308", "-1.0e+308", "5.0e-324", "1e7", "1e-300", ".nan", ".inf", "-.inf", "0", "-1", "99999999999999999999999",
           "''", "abc", "[]", "{}", "null", "true", "[1, 2, 3]", "[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]", "*a", "&a 1",
           "!!binary aGVsbG8=", "!!python/object:os.system {}", "2001-12-14", "0x10", "1_000", "\"\\x00\"", "~", "-",
           "{a: *b}", "[" * 500, "'" + "x" * 5000 + "'", "0.0001", "1.0e-9", "1000000", "uniform(1, 2)",
           "normal(0, -1)", "uniform([0.1], [0.2, 0.3])"]


def _mutate(data: st.DataObject, text: str) -> str:
    """``text`` with a few mutations drawn by hypothesis."""
    lines = text.split("\n")
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        kind = data.draw(st.sampled_from(["value", "value", "value", "drop", "repeat", "cut", "insert", "indent"]))
        i = data.draw(st.integers(0, max(0, len(lines) - 1)), label="line")
        line = lines[i] if lines else ""
        if kind == "value" and ":" in line:
            head = line[: line.index(":") + 1]
            lines[i] = f"{head} {data.draw(st.sampled_from(HOSTILE) | st.text(max_size=20), label='value')}"
        elif kind == "drop" and lines:
            del lines[i]
        elif kind == "repeat":
            lines.insert(i, line)
        elif kind == "cut":
            lines[i] = line[: data.draw(st.integers(0, len(line)), label="cut at")]
        elif kind == "insert":
            lines.insert(i, data.draw(st.text(max_size=40), label="inserted"))
        elif kind == "indent":
            lines[i] = "  " * data.draw(st.integers(1, 4)) + line
    return "\n".join(lines)


def _flip(data: st.DataObject, raw: bytes) -> bytes:
    """``raw`` with bytes changed, cut short, or a range repeated."""
    b = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        kind = data.draw(st.sampled_from(["byte", "cut", "repeat", "delete"]))
        i = data.draw(st.integers(0, max(0, len(b) - 1)), label="at")
        if kind == "byte" and b:
            b[i] = data.draw(st.integers(0, 255), label="byte")
        elif kind == "cut":
            del b[i:]
        elif kind == "repeat":
            j = data.draw(st.integers(i, min(len(b), i + 200)))
            b[j:j] = b[i:j]
        elif kind == "delete":
            del b[i: i + data.draw(st.integers(1, 50))]
    return bytes(b)


class Cases:
    """Counts the cases of one file kind and keeps the slowest."""

    def __init__(self, kind: str):
        self.kind, self.n, self.worst = kind, 0, 0.0

    def time(self, t0: float) -> None:
        dt = time.perf_counter() - t0
        self.n += 1
        self.worst = max(self.worst, dt)
        FUZZ_REPORT[self.kind] = (self.n, self.worst)
        assert dt < SLOW, f"a {self.kind} case took {dt:.1f} s"

    def report(self) -> None:
        print(f"\nfuzz {self.kind}: {self.n} cases, slowest {self.worst:.2f} s")


def _one_line_per_problem(err: str, path: Path) -> None:
    assert "Traceback" not in err, err
    lines = err.strip().split("\n")
    assert lines and all(line.startswith("ppc-mujoco: error: ") for line in lines), err
    assert str(path) in lines[0], err


FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=os.environ.get("PPC_MUJOCO_FUZZ_RANDOM") is None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def base_scenario() -> str:
    return (SCENARIOS / "paper.yaml").read_text().replace("model: ../models/two_link.xml",
                                                          f"model: {ROOT / 'models' / 'two_link.xml'}")


def test_fuzz_scenario_files(tmp_path, base_scenario):
    cases = Cases("scenario")
    path = tmp_path / "fuzzed.yaml"

    @FUZZ
    @given(st.data())
    def case(data):
        path.write_text(_mutate(data, base_scenario), errors="surrogateescape")
        out, err = io.StringIO(), io.StringIO()
        t0 = time.perf_counter()
        with redirect_stdout(out), redirect_stderr(err):
            code = cli.main(["validate", str(path)])
        cases.time(t0)
        assert code in (cli.EXIT_OK, cli.EXIT_BAD_INPUT), err.getvalue()
        if code == cli.EXIT_BAD_INPUT:
            _one_line_per_problem(err.getvalue(), path)

    case()
    cases.report()


SWEEP = f"""name: fz
base: {SCENARIOS / 'paper.yaml'}
seed: 3
n: 4
batch: 2
set:
  duration: 0.2
vary:
  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])
  physics.kv: [[2000, 600], [20, 6]]
"""


def test_fuzz_sweep_files(tmp_path):
    cases = Cases("sweep")
    path = tmp_path / "fz.yaml"

    @FUZZ
    @given(st.data())
    def case(data):
        path.write_text(_mutate(data, SWEEP), errors="surrogateescape")
        t0 = time.perf_counter()
        try:
            sweep = load_sweep(path)
            estimate.check(estimate.of_sweep_runs(sweep.n_runs, sweep.n, sweep.run_steps, tmp_path), path, allow=False)
        except PpcError as exc:
            assert str(exc).startswith(str(path)) and "Traceback" not in str(exc), str(exc)
        cases.time(t0)

    case()
    cases.report()


@pytest.fixture(scope="module")
def rows_made(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzzrows")
    path = tmp / "fz.yaml"
    path.write_text(SWEEP)
    sweep = load_sweep(path)
    run_sweep(sweep, rows_path=tmp / "fz.csv", out=tmp, threads=1)
    paths = SweepPaths.of(tmp / "fz.csv")
    return sweep, paths.csv.read_bytes(), paths.provenance.read_bytes()


def test_fuzz_rows_and_provenance(tmp_path, rows_made):
    sweep, rows, prov_bytes = rows_made
    prov = provenance(sweep)
    paths = SweepPaths.of(tmp_path / "fz.csv")
    cases = Cases("rows")

    @FUZZ
    @given(st.data())
    def case(data):
        which = data.draw(st.sampled_from(["rows", "rows", "provenance"]), label="file")
        paths.csv.write_bytes(_flip(data, rows) if which == "rows" else rows)
        paths.provenance.write_bytes(_flip(data, prov_bytes) if which == "provenance" else prov_bytes)
        t0 = time.perf_counter()
        try:
            found = _resume(sweep, paths, prov)
        except PpcError as exc:
            line = str(exc)
            assert "\n" not in line and "Traceback" not in line, line
        else:
            if found is not None:
                done, journal, _ = found
                journal.close()
                assert all(r == dict(r) for r in done.values())
        cases.time(t0)

    case()
    cases.report()
