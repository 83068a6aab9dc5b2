"""tetcast.render_distributed with mpi4py under mpirun (2 and 3 ranks): rank 0's images
equal the single-process render within 1e-5. Skipped without mpi4py or mpirun, unless
TETCAST_MPI=1 (.ci/mpi.sh sets it after installing both): then their absence fails."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def _have():
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return "mpi4py is not installed"
    if shutil.which("mpirun") is None:
        return "mpirun is not on the PATH"
    return None


@pytest.mark.parametrize("ranks", [2, 3])
def test_mpi4py_render_equals_single_process(ranks):
    why = _have()
    if why:
        if os.environ.get("TETCAST_MPI") == "1":
            pytest.fail(why)
        pytest.skip(why)
    r = subprocess.run(
        ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks),
         sys.executable, str(HERE / "mpi_render.py")],
        capture_output=True, text=True, timeout=300, cwd=HERE,
        env={**os.environ, "OMPI_MCA_btl": "self,tcp", "OMPI_MCA_btl_tcp_if_include": "lo",
             "OMPI_MCA_oob_tcp_if_include": "lo"},
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"on {ranks} ranks" in r.stdout, r.stdout
