"""What a visit of gauss-seidel reads again after setting an FMU's inputs, in the C loop and in Python: an FMU read
after its step anyway reads only the outputs that depend on the inputs just set (an output that does not cannot
change), one read only at its visit reads them all. Echo (tests/fmus_c) declares its y2 independent of u although
y2 follows u at once: a row shows whether y2 was read again after u was set."""
from pathlib import Path

import numpy as np
import pytest

from hydraulic_vsc import yardstick
from hydraulic_vsc.master import CoSimulation, native
from test_native import assert_same, both

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("reread")
    return {name: yardstick.build(name, out, HERE / "fmus_c") for name in ("Echo", "Feedthrough")}


def test_an_fmu_read_after_its_step_reads_again_only_what_depends_on_its_inputs(monkeypatch, c_fmus):
    """`user` takes echo.y2 (no feedthrough declared): it is visited first, so echo is read after its step; y1
    (declared on u) and y3 (no dependencies attribute: on every input) are read again after u is set, in one
    call (the columns apart), y2 is not. `alone`, whose outputs nothing takes, is read only at its visit:
    all of them there."""
    sine = {"type": "sine", "amplitude": 1.0, "frequency": 1.0}
    system = CoSimulation({"user": c_fmus["Feedthrough"], "echo": c_fmus["Echo"], "alone": c_fmus["Echo"]},
                          [("echo.y2", "user.u")], signals={"echo.u": sine, "alone.u": sine})
    fast, slow = both(monkeypatch, lambda: system.run(0.1, 1.0))
    assert fast.native and not slow.native
    assert_same(fast, slow)
    u = fast["echo.u"]
    assert np.ptp(u) > 1
    assert fast["echo.y1"].tolist() == (u + 1).tolist()
    assert fast["echo.y3"].tolist() == (u + 3).tolist()
    # as read after the step before, with the u of then (row 0: as read after initialization)
    assert fast["echo.y2"].tolist() == [u[0] + 2, *(u[:-1] + 2)]
    assert fast["user.u"].tolist() == fast["echo.y2"].tolist()
    assert fast["alone.y2"].tolist() == (fast["alone.u"] + 2).tolist()
    # the C plan's reads: one call each
    columns = [c for c in fast if c != "time"]
    reads = [(kind, [columns[i] for i in at]) for kind, _, at in native._PLANS[system][1].handlers if at]
    assert reads == [("get", ["user.y"]), ("get", ["echo.y1", "echo.y3"]),
                     ("get", ["alone.y1", "alone.y2", "alone.y3"]), ("read", ["echo.y1", "echo.y2", "echo.y3"])]
