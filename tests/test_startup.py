"""What a command imports: Rerun only when an ``.rrd`` or a live view is written (its import
is about 0.3 s of every start-up)."""

import subprocess
import sys

import pytest

from .conftest import ROOT

PROBE = """
import sys
from pathlib import Path
import ppc_mujoco.cli
from ppc_mujoco.sinks.outputs import run_sinks
loaded = "rerun" in sys.modules
sinks, _ = run_sinks(Path(sys.argv[1]), "probe", rrd=sys.argv[2] == "rrd")
print(loaded, "rerun" in sys.modules, len(sinks))
"""


@pytest.mark.parametrize("rrd", [False, True])
def test_rerun_is_imported_only_for_an_rrd(tmp_path, rrd):
    out = subprocess.run([sys.executable, "-c", PROBE, str(tmp_path), "rrd" if rrd else "mcap"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", str(rrd), "2" if rrd else "1"]


#: Modules of other commands that ``run`` must not import (their start-up: the studies' and
#: sweeps' pydantic models, the figures, a recording's re-run, matplotlib).
OTHER_COMMANDS = ("ppc_mujoco.apps.studies", "ppc_mujoco.apps.golden", "ppc_mujoco.apps.sweep", "ppc_mujoco.apps.executors",
                  "ppc_mujoco.apps.plots", "ppc_mujoco.sinks.replay", "ppc_mujoco.spec.study", "ppc_mujoco.spec.sweep",
                  "matplotlib")

RUN_PROBE = """
import sys
import ppc_mujoco.cli
code = ppc_mujoco.cli.main(["run", sys.argv[1], "--out", sys.argv[2], "--no-rrd", "-q"])
print(code, *sorted(m for m in sys.argv[3:] if m in sys.modules))
"""


def test_run_imports_only_what_it_uses(tmp_path, short_scenario):
    out = subprocess.run([sys.executable, "-c", RUN_PROBE, str(short_scenario(0.05)), str(tmp_path), *OTHER_COMMANDS], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == ["0"], out
    assert (tmp_path / "short.mcap").is_file()
