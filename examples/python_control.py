"""Run fxtc's closed loop with python-control (``pip install fxtc[control]``).

Run it from the repository root::

    python examples/python_control.py                  # 20 s of Example A with a fault
    python examples/python_control.py --t-end 0.5
    FXTC_EXAMPLE_T_END=0.5 python examples/python_control.py

It builds the sampled-data loop of Example A twice - as one system
(:func:`fxtc.control.closed_loop`) and by connecting the parts
(:func:`fxtc.control.plant_system` sampled at the controller's period, and
:func:`fxtc.control.controller_system`) - simulates both with
:func:`control.input_output_response`, and compares them with :func:`fxtc.simulate`.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from collections.abc import Sequence

import control as ct
import fxtc
import numpy as np
from fxtc.control import closed_loop, controller_system, initial_state, plant_system
from fxtc.faults import AdditiveFault, Incipient


def main(argv: Sequence[str] | None = None) -> int:
    """Run the closed loop in python-control and compare it with :func:`fxtc.simulate`.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``): ``--t-end T``.

    Returns
    -------
    int
        0 if python-control and :func:`fxtc.simulate` agree to 1e-9.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=None, help="horizon [s] (default 20)")
    args = parser.parse_args(argv)
    env = os.environ.get("FXTC_EXAMPLE_T_END")
    t_end = args.t_end or (float(env) if env else 20.0)

    dt = 1e-3
    T0 = min(10.0, t_end / 2)  # fault onset inside the horizon
    plant = fxtc.plants.ExampleA(AdditiveFault(Incipient(T0, 8.0)))
    ctrl = fxtc.presets.example_a("compensated")
    x0 = [0.2, -0.3]
    reference = fxtc.Sine(0.5, 1.0)

    # Time grid t_k = k dt and the reference samples, one row per input.
    K = round(t_end / dt) + 1
    T = np.arange(K) * dt
    U = np.array([reference(t) for t in T]).T
    X0 = initial_state(x0, ctrl)  # plant state, then ctrl.get_state()

    # 1. The whole loop as one discrete-time system.
    loop = closed_loop(plant, ctrl, dt)
    tic = time.perf_counter()
    resp = ct.input_output_response(loop, T, U, X0=X0)
    t_loop = time.perf_counter() - tic

    # 2. The parts, connected by signal name (y1, y2 and u), all on the timebase dt.
    parts = ct.interconnect(
        [plant_system(plant, dt), controller_system(ctrl, dt)],
        inplist=["fxtc_controller.xd", "fxtc_controller.xd_dot", "fxtc_controller.xd_ddot"],
        inputs=["xd", "xd_dot", "xd_ddot"],
        outlist=["fxtc_plant.x1", "fxtc_plant.x2", "fxtc_controller.u"],
        outputs=["x1", "x2", "u"],
    )
    tic = time.perf_counter()
    resp2 = ct.input_output_response(parts, T, U, X0=X0)
    t_parts = time.perf_counter() - tic

    # 3. The same run with fxtc.simulate (on a copy: the controller above was never stepped).
    tic = time.perf_counter()
    res = fxtc.simulate(plant, copy.copy(ctrl), x0, t_end, dt, reference, progress=False)
    t_sim = time.perf_counter() - tic

    err_x = float(np.max(np.abs(resp.outputs[:2].T - res.x)))
    err_u = float(np.max(np.abs(resp.outputs[2] - res.u)))
    err_parts = float(np.max(np.abs(resp2.outputs - resp.outputs)))
    print(loop)
    print(
        f"{K} samples: closed_loop {t_loop:.3f} s, interconnection {t_parts:.3f} s, "
        f"fxtc.simulate {t_sim:.3f} s"
    )
    us = 1e6 / K
    print(
        f"per sample: closed_loop {t_loop * us:.1f} us, interconnection {t_parts * us:.1f} us, "
        f"fxtc.simulate {t_sim * us:.1f} us"
    )
    print(f"max |x - x_simulate| = {err_x:.3g}, max |u - u_simulate| = {err_u:.3g}")
    print(f"max |interconnection - closed_loop| = {err_parts:.3g}")
    print(f"final theta_hat (from the system state): {resp.states[3:5, -1]}")
    return 0 if max(err_x, err_u, err_parts) <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
