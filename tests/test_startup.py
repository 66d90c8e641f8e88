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
