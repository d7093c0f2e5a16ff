"""A closed loop written in C for the tests: the plant integrated by RK4, driven by an exported controller.

This is independent of the engine's loop: the plant step (classical RK4 with
``substeps`` steps per sample, the command held over the sample, the disturbance
evaluated at every stage) is written here in C by hand. Only the plant's
right-hand side and disturbance come from CasADi's code generation of the
problem's dynamics (the plant, not the controller); the controller is whatever
``ftcontrol export`` wrote. With ``--reference input`` the harness also evaluates
``y_r`` and its derivatives (CasADi code of the derived reference Functions) and
passes them in ``ref``.
"""
from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np

from ftcontrol.simulation import build_loop

HARNESS = r"""
#include <stddef.h>
#include "{P}.h"
#include "plant_fns.h"

static void stage(double t, const double *x, const double *u, const double *p, double *k) {{
    double d[PLANT_ND + 1];
    const double *arg[plant_rhs_SZ_ARG + plant_dist_SZ_ARG];
    double *res[plant_rhs_SZ_RES + plant_dist_SZ_RES];
    arg[0] = &t; arg[1] = x; res[0] = d;
    plant_dist(arg, res, 0, 0, 0);
    arg[0] = &t; arg[1] = x; arg[2] = u; arg[3] = d; arg[4] = p; res[0] = k;
    plant_rhs(arg, res, 0, 0, 0);
}}

/* N ticks from x0; X (N x NX), U (N x NU), Z (N x NZ, the controller state after the tick), codes (N).
   Returns the number of ticks run (stops after a negative code). */
long harness_run(long N, int substeps, double dt, const double *x0, const double *p,
                 double *X, double *U, double *Z, int *codes) {{
    {P}_state s;
    {P}_real xr[{P}_NX], ur[{P}_NU], rr[{P}_NREF + 1], x0r[{P}_NX];
    double x[{P}_NX], xs[{P}_NX], u[{P}_NU], k0[{P}_NX], k1[{P}_NX], k2[{P}_NX], k3[{P}_NX], r[{P}_NREF + 1];
    long j;
    int i, m, code;
    for (m = 0; m < {P}_NX; ++m) {{ x[m] = x0[m]; x0r[m] = ({P}_real)x0[m]; }}
    {P}_init(&s, x0r);
    for (j = 0; j < N; ++j) {{
        double t = (double)j * dt, h = dt / substeps;
        for (m = 0; m < {P}_NX; ++m) {{ X[j * {P}_NX + m] = x[m]; xr[m] = ({P}_real)x[m]; }}
        if ({P}_NREF > 0) {{
            const double *arg[plant_ref_SZ_ARG + 1];
            double *res[plant_ref_SZ_RES + 1];
            arg[0] = &t; res[0] = r;
            plant_ref(arg, res, 0, 0, 0);
            for (m = 0; m < {P}_NREF; ++m) rr[m] = ({P}_real)r[m];
        }}
        code = {P}_step(&s, ({P}_real)t, xr, {P}_NREF > 0 ? rr : NULL, ur);
        codes[j] = code;
        for (m = 0; m < {P}_NU; ++m) {{ u[m] = (double)ur[m]; U[j * {P}_NU + m] = u[m]; }}
        for (m = 0; m < {P}_NZ; ++m) Z[j * {P}_NZ + m] = (double)s.z[m];
        if (code < 0) return j + 1;
        for (i = 0; i < substeps; ++i) {{   /* classical RK4, command held */
            double ti = t + i * h;
            stage(ti, x, u, p, k0);
            for (m = 0; m < {P}_NX; ++m) xs[m] = x[m] + (0.5 * h) * k0[m];
            stage(ti + 0.5 * h, xs, u, p, k1);
            for (m = 0; m < {P}_NX; ++m) xs[m] = x[m] + (0.5 * h) * k1[m];
            stage(ti + 0.5 * h, xs, u, p, k2);
            for (m = 0; m < {P}_NX; ++m) xs[m] = x[m] + (1.0 * h) * k2[m];
            stage(ti + 1.0 * h, xs, u, p, k3);
            for (m = 0; m < {P}_NX; ++m) x[m] = x[m] + (h / 6.0) * (k0[m] + 2 * k1[m] + 2 * k2[m] + k3[m]);
        }}
    }}
    return N;
}}
"""

FLAGS = ["-std=c99", "-O2", "-fno-math-errno", "-fno-trapping-math", "-ffp-contract=off"]


def reference_function(problem) -> ca.Function:
    """``t -> r``: ``y_r`` and its first ``n`` derivatives per channel, stacked (the ``ref`` layout)."""
    from symbolic.design.backstepping import derive_channels
    from symbolic.codegen.laws import law_functions

    t = ca.SX.sym("t")
    parts = [law_functions(law).reference(t) for law in derive_channels(problem)]
    return ca.Function("plant_ref", [t], [ca.vertcat(*parts)], ["t"], ["r"])


def build_harness(problem, export_dir: Path, prefix: str, build_dir: Path, reference_input: bool = False):
    """Compile the exported controller with the plant and the RK4 loop into one shared library."""
    model = build_loop(problem, "proposed")
    assert model.integrator == "rk4", "the C loop integrates by classical RK4 only"
    rhs = ca.Function("plant_rhs", model.rhs.sx_in(), model.rhs.call(model.rhs.sx_in()), model.rhs.name_in(), model.rhs.name_out())
    dist = ca.Function("plant_dist", model.disturbance.sx_in(), model.disturbance.call(model.disturbance.sx_in()))
    gen = ca.CodeGenerator("plant_fns.c", {"with_header": True, "prefix": "plant_"})
    gen.add(rhs)
    gen.add(dist)
    gen.add(reference_function(problem) if reference_input else ca.Function("plant_ref", [ca.SX.sym("t")], [ca.SX.zeros(1)]))
    build_dir.mkdir(parents=True, exist_ok=True)
    gen.generate(str(build_dir) + "/")
    header = (build_dir / "plant_fns.h").read_text()
    (build_dir / "plant_fns.h").write_text(header + f"\n#define PLANT_ND {max(1, model.nd)}\n")
    (build_dir / "harness.c").write_text(HARNESS.format(P=prefix))
    lib = build_dir / f"harness_{prefix}.so"
    cmd = ["gcc", "-shared", "-fPIC", *FLAGS, "-I", str(export_dir), "-I", str(build_dir), "-o", str(lib),
           str(build_dir / "harness.c"), str(build_dir / "plant_fns.c"), str(export_dir / f"{prefix}.c"),
           str(export_dir / f"{prefix}_tick.c"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return CLoop(ctypes.CDLL(str(lib)), model, problem)


class CLoop:
    """The compiled closed loop: `run` returns states, commands, controller states and codes per tick."""

    def __init__(self, lib, model, problem):
        self.lib, self.model, self.problem = lib, model, problem
        f = lib.harness_run
        f.restype = ctypes.c_long
        dp = ctypes.POINTER(ctypes.c_double)
        f.argtypes = [ctypes.c_long, ctypes.c_int, ctypes.c_double, dp, dp, dp, dp, dp, ctypes.POINTER(ctypes.c_int)]

    def run(self, samples: int, nz: int) -> dict:
        m = self.model
        x0 = np.ascontiguousarray(m.x0, dtype=float)
        p = np.ascontiguousarray(m.p0 if m.p0 else [0.0], dtype=float)
        X = np.zeros((samples, m.nx)); U = np.zeros((samples, m.nu)); Z = np.zeros((samples, nz))
        codes = np.zeros(samples, dtype=np.intc)
        dp = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
        n = self.lib.harness_run(samples, int(m.substeps), float(m.sample_time), dp(x0), dp(p), dp(X), dp(U), dp(Z),
                                 codes.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        return {"x": X[:n].T, "u": U[:n].T, "z": Z[:n].T, "code": codes[:n].copy()}
