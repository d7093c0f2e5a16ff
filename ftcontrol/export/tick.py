"""The exported tick as CasADi Functions: the engine's controller tick, adapted to the C contract.

`ftcontrol export` generates C from two Functions built here:

* ``NAME_tick(t, x, ref, z) -> (z_next, u, sent, fault)``: the engine's own
  controller tick (the Function the simulator composes with the plant step,
  `docs/timing.md`), with its state blocks stacked into one vector ``z`` and two
  adaptations for a target:

  - the tick index is ``j = round(t / sample_time)`` (the simulator's grid
    ``t_j = j * sample_time``; the dwell time counts ticks);
  - with ``reference = "input"`` the law reads ``y_r`` and its first ``n``
    derivatives per channel from ``ref`` instead of computing them from ``t``.

* ``NAME_start(x0) -> z0``: the controller state at ``t = 0``
  (``xi = x_n(0)``, ``Dhat = 0``, ``theta = theta0``, no event yet).

The network delay is the plant's business: the exported controller applies its
own command at once (the model is built with ``delay_samples = 0``), so the
observer is driven by the command it returns.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca

from ftcontrol.simulation import LoopModel, controller_tick

#: What each block of the exported state holds: (name, meaning, unit hint).
BLOCK_DOCS = {
    "xi": "observer state xi per channel (Eq. 8); z = x_n - xi",
    "dhat": "disturbance estimate Dhat per channel (Eq. 9), in units of x_n per second (it enters x_n')",
    "theta": "trigger state theta per channel (Eq. 28 for the dynamic rule; the integral for the integral rule; 0 if none)",
    "v_held": "channel command v held since each channel's last event",
    "u_cmd": "physical command held (before saturation), in input units",
    "k_last": "tick index round(t / dt) of each channel's last event (-1e9 before the first)",
    "c": "command-filter states (singularity = \"filter\" only)",
    "started": "0 before the first tick, then 1 (the first tick always transmits)",
}


@dataclass(frozen=True)
class ExportedTick:
    """The Functions and the layout that `ftcontrol.export.writer` turns into C.

    Attributes
    ----------
    tick : casadi.Function
        ``(t, x, ref, z) -> (z_next, u, sent, fault)``.
    start : casadi.Function
        ``(x0) -> z0``.
    blocks : tuple of (str, int)
        Name and length of each block of ``z``, in order.
    nref : int
        Length of ``ref`` (0 with a compiled reference).
    ref_layout : tuple of int
        Reference values per channel (``n_j + 1``), empty with a compiled reference.
    model : LoopModel
        The loop model the tick was built from (delay removed).
    """

    tick: ca.Function
    start: ca.Function
    blocks: tuple
    nref: int
    ref_layout: tuple
    model: LoopModel

    @property
    def nz(self) -> int:
        """Length of the controller state ``z``."""
        return int(sum(n for _, n in self.blocks))

    @property
    def work_sizes(self) -> tuple:
        """``(sz_w, sz_iw)``: work entries the generated ``tick`` and ``start`` need (often 0)."""
        f, g = self.tick, self.start
        return max(int(f.sz_w()), int(g.sz_w())), max(int(f.sz_iw()), int(g.sz_iw()))


def _reference_law(problem, model: LoopModel):
    """The derived law with the reference as data: ``(t, x, dhat, [c; r]) -> (u*, e1, e_n, [c'; 0])``."""
    from symbolic.design.backstepping import derive_channels
    from symbolic.codegen.laws import law_functions

    plant = problem.plant
    laws = [law_functions(law) for law in derive_channels(problem)]
    widths = tuple(lf.n + 1 for lf in laws)
    nc = model.nc
    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.nx)
    dhat, c = ca.SX.sym("dhat", model.m), ca.SX.sym("c", nc + sum(widths))
    us, e1s, ens, cds, kc, kr = [], [], [], [], 0, nc
    for j, (lf, idx) in enumerate(zip(laws, plant.channel_state_index)):
        xs = ca.vertcat(*[x[i] for i in idx])
        r = c[kr : kr + widths[j]]
        kr += widths[j]
        args = [t, r, xs, dhat[j]]
        if lf.has_filter:
            args.append(c[kc : kc + lf.n_filter])
            cds.append(lf.filter_rhs(t, xs, dhat[j], c[kc : kc + lf.n_filter]))  # filter_rhs takes y_r from t
            kc += lf.n_filter
        e = lf.errors_r(*args)
        us.append(lf.u_star_r(*args))
        e1s.append(e[0])
        ens.append(e[lf.n - 1])
    c_dot = ca.vertcat(*cds, ca.SX.zeros(sum(widths)))
    law = ca.Function("law_ref", [t, x, dhat, c], [ca.vertcat(*us), ca.vertcat(*e1s), ca.vertcat(*ens), c_dot],
                      ["t", "x", "dhat", "c"], ["u_star", "e1", "e_n", "c_dot"])
    return law, widths


def controller_tick_function(model: LoopModel) -> ca.Function:
    """The simulator's controller tick of ``model`` (`ftcontrol.simulation.controller_tick`).

    It is the one Function both ``ftcontrol simulate`` (composed with the plant
    step) and the export run.

    Parameters
    ----------
    model : LoopModel
    """
    return controller_tick(model)


def build_exported_tick(problem, model: LoopModel, reference: str = "compiled", prefix: str = "ctl") -> ExportedTick:
    """Adapt the engine's controller tick to the exported calling convention.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem ``model`` was built from (needed for ``reference = "input"``).
    model : LoopModel
        From `ftcontrol.simulation.build_loop` with the controller ``"proposed"``.
    reference : {"compiled", "input"}
        Whether ``y_r`` and its derivatives are computed from ``t`` inside the tick
        or read from ``ref``.
    prefix : str
        Prefix of the Function names (``prefix_tick``, ``prefix_start``).

    Returns
    -------
    ExportedTick

    Raises
    ------
    ValueError
        If the tick has an input the export cannot feed (a non-empty one that is
        neither state, measurement nor tick index).
    """
    model = dataclasses.replace(model, actuator=dataclasses.replace(model.actuator, delay_samples=0))
    ref_layout: tuple = ()
    nref = 0
    if reference == "input":
        law, ref_layout = _reference_law(problem, model)
        nref = int(sum(ref_layout))
        model = dataclasses.replace(model, law=law, c_init=_padded_c_init(model, nref))
    elif reference != "compiled":
        raise ValueError(f"reference must be 'compiled' or 'input', not {reference!r}")
    inner = controller_tick_function(model)
    names_in, names_out = list(inner.name_in()), list(inner.name_out())
    state = [n for n in names_in if f"{n}_next" in names_out]
    blocks = [(n, inner.size1_in(n) - (nref if n == "c" else 0)) for n in state]
    nz = sum(n for _, n in blocks)
    t, x, ref, z = ca.SX.sym("t"), ca.SX.sym("x", model.nx), ca.SX.sym("ref", nref), ca.SX.sym("z", nz)
    args, k = {}, 0
    for name, n in blocks:
        args[name] = z[k : k + n]
        k += n
    if nref:
        args["c"] = ca.vertcat(args["c"], ref)  # the reference rides in the tail of the law's c input
    args["j"] = ca.floor(t / float(model.sample_time) + 0.5)
    args["x"] = x
    constants = _constant_blocks(model)
    for name in names_in:
        if name in args:
            continue
        if not inner.nnz_in(name):
            args[name] = ca.SX(inner.size1_in(name), inner.size2_in(name))
        elif name in constants and constants[name].size == inner.nnz_in(name):
            # A constant block of the engine state (runtime gains): compiled in with the
            # problem's values, which CasADi folds into the generated code.
            args[name] = ca.SX(ca.DM(constants[name]))
        else:
            raise ValueError(f"the controller tick has an input {name!r} the export cannot feed")
    res = inner.call(args)
    nexts = [res[f"{n}_next"] for n in state]
    if nref:
        nexts[state.index("c")] = nexts[state.index("c")][: inner.size1_in("c") - nref]
    ev = res["event"]
    sent = ca.SX(0)
    for i in range(ev.numel()):
        sent = ca.logic_or(sent, ev[i])
    tick = ca.Function(f"{prefix}_tick", [t, x, ref, z], [ca.vertcat(*nexts), res["u_applied"], sent, res["fault"]],
                       ["t", "x", "ref", "z"], ["z_next", "u", "sent", "fault"], {"cse": True})
    start = _start_function(model, blocks, f"{prefix}_start", nref)
    return ExportedTick(tick, start, tuple(blocks), nref, tuple(ref_layout), model)


def _constant_blocks(model: LoopModel) -> dict:
    """Block name -> value of the simulator's initial engine state (for ``x0 = 0``)."""
    from ftcontrol.simulation.layout import StateLayout
    from ftcontrol.simulation.runner import initial_state

    return StateLayout.of(model).split(initial_state(model, [0.0] * model.nx))


def _padded_c_init(model: LoopModel, nref: int) -> ca.Function:
    x0 = ca.SX.sym("x0", model.nx)
    base = model.c_init(x0) if model.c_init is not None else ca.SX(0, 1)
    return ca.Function("c_init", [x0], [ca.vertcat(base, ca.SX.zeros(nref))], ["x0"], ["c0"])


def _start_function(model: LoopModel, blocks: list, name: str, nref: int) -> ca.Function:
    """``(x0) -> z0``: the controller blocks of the simulator's `initial_state` at ``t = 0``.

    Blocks that depend on the initial state (``xi = x_n(x0)``, the filter states
    ``c = c_init(x0)``) are CasADi expressions in ``x0``; every other block takes the
    constant the simulator starts from.
    """
    x0 = ca.SX.sym("x0", model.nx)
    constants = _constant_blocks(model)
    parts = []
    for block, n in blocks:
        if block == "xi":
            parts.append(model.observer_terms(0.0, x0)[0])
        elif block == "c":
            parts.append(model.c_init(x0)[: model.nc - nref] if model.c_init is not None else ca.SX(0, 1))
        elif block in constants and constants[block].size == n:
            parts.append(ca.SX(ca.DM(constants[block])))
        else:
            raise ValueError(f"no initial value known for the controller state {block!r}")
    return ca.Function(name, [x0], [ca.vertcat(*parts)], ["x0"], ["z0"])


def start_state(exported: ExportedTick, x0) -> list:
    """``z0`` for the initial state ``x0`` (a convenience for tests and the loader).

    Parameters
    ----------
    exported : ExportedTick
    x0 : sequence of float
    """
    import numpy as np

    return np.asarray(exported.start(x0), dtype=float).reshape(-1).tolist()


__all__ = ["BLOCK_DOCS", "ExportedTick", "build_exported_tick", "start_state"]
