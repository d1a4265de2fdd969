"""libcosim (Open Simulation Platform), an independent master, runs the same two FMUs.

Its fixed-step algorithm is Jacobi, so it must agree with our master's jacobi coupling. The reference
step of F_d is applied through libcosim's override manipulator before each step.
"""
import numpy as np
import pytest

from hydraulic_vsc import api

libcosimpy = pytest.importorskip("libcosimpy")
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

H, N, T_STEP = 0.003, 300, 0.3  # 0.9 s, reference step at 0.3 s


def libcosim_run(sc):
    ex = CosimExecution.from_step_size(int(round(H * 1e9)))
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
           for name, path in sc.fmus.items()}
    vr = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in idx.items()}
    for source, dest in sc.connections:
        (a, y), (b, u) = source.split("."), dest.split(".")
        ex.connect_real_variables(idx[a], vr[a][y], idx[b], vr[b][u])
    override = CosimManipulator.create_override()
    ex.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    names = ["F", "x", "p_i", "p_o"]
    rows = []
    for k in range(N):
        t = k * H
        override.slave_real_values(idx["controller"], [vr["controller"]["F_d"]], [1000.0 if t >= T_STEP else 0.0])
        ex.step(1)
        rows.append(observer.last_real_values(idx["plant"], [vr["plant"][n] for n in names]))
    return np.array(rows), names


def test_libcosim_agrees_with_jacobi(fmu_dir):
    sc = api.load_scenario()
    sc.signals = {"controller.F_d": {"type": "step", "time": T_STEP, "initial": 0.0, "final": 1000.0}}
    sc.fmus = {"controller": str(fmu_dir / "VSCForceController.fmu"), "plant": str(fmu_dir / "HydraulicActuator.fmu")}
    theirs, names = libcosim_run(sc)
    ours = api.run(sc, coupling="jacobi", stop_time=N * H)
    mine = np.column_stack([ours[f"plant.{n}"][1:N + 1] for n in names])  # libcosim observes after each step
    assert np.ptp(mine[:, 0]) > 20, "the reference step must move the force"
    scale = np.ptp(mine, axis=0)
    err = np.abs(mine - theirs).max(axis=0) / scale
    assert err.max() < 1e-9, dict(zip(names, err))
    # and it is not what gauss-seidel gives: the one-step delay is visible
    gs = api.run(sc, coupling="gauss-seidel", stop_time=N * H)
    assert np.abs(gs["plant.F"][1:N + 1] - mine[:, 0]).max() > 1e-3 * scale[0]
