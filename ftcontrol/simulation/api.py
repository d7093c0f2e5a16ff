"""`simulate(problem, controller="proposed", **overrides) -> SimulationResult`.

Turns a `Problem` and a controller name into a `LoopModel` (plant, input maps,
disturbances and lumped disturbance converted SymPy -> CasADi by
`symbolic.codegen.laws.expr_function`; the law from `ftcontrol.controllers`),
validates the simulation settings, runs the compiled engine and labels the
result. Engines are cached per loop within the process (and the compiled C per
content hash by `symbolic.codegen.compiler`), so a second run of the same loop costs only
the simulation itself.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings
import weakref
from types import SimpleNamespace
from typing import Optional

import casadi as ca
import numpy as np
import sympy as sp

from symbolic.errors import InputError
from symbolic.problem.file import revalidate, validate_settings
from symbolic.problem import Problem
from symbolic.problem.settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings

from .actuator import HOLD_MODES, OLD_HOLD_CODES, ActuatorSettings
from ..controllers import SCHEMES, build_controller, check_controller_name
from .model import LoopModel
from .runner import Engine, first_fault
from .faults import diagnose
from .runtime import structure_payload
from .result import SimulationResult
from ..triggers import TriggerSpec

_SECTIONS = {"simulation": SimulationSettings, "trigger": TriggerSettings, "observer": ObserverSettings, "controller": ControllerSettings}
_ENGINE_OPTIONS = ("hold", "compiled", "parameters", "seed", "verify", "record", "vector_math")
_ENGINES: dict = {}
_ARG = "simulate() argument"



def hold_mode(name: str, source: str = _ARG) -> str:
    """The hold mode ``name`` stands for (`ftcontrol.simulation.actuator.HOLD_MODES`); old spellings warn.

    Parameters
    ----------
    name : str
        ``"physical"`` (hold the physical command ``u``, the default) or
        ``"channel"`` (hold the channel commands ``v``); ``"u"``/``"v"`` are the old names.
    source : str
        Named in messages.

    Returns
    -------
    str
        ``"physical"`` or ``"channel"``.

    Raises
    ------
    InputError
        For any other value, naming ``hold`` and what is allowed.
    """
    if isinstance(name, str) and name in OLD_HOLD_CODES:
        warnings.warn(f"{source}: hold: {name!r} is deprecated; write hold={OLD_HOLD_CODES[name]!r}", FutureWarning, stacklevel=3)
        return OLD_HOLD_CODES[name]
    if not isinstance(name, str) or name not in HOLD_MODES:
        raise InputError("hold", f"must be 'physical' (hold the physical command u, default) or 'channel' (hold the channel "
                         f"commands v), got {name!r}", source)
    return name

#: Largest number of samples one `simulate` run records (10^7: 10^4 s at 1 kHz).
MAX_SAMPLES = 10_000_000


# ---------------------------------------------------------------------------- overrides
def _plain(value):
    """NumPy arrays and scalars as the plain Python values a problem file would hold."""
    if isinstance(value, np.ndarray):
        return tuple(value.reshape(-1).tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def apply_overrides(problem: Problem, overrides: dict) -> tuple[Problem, dict]:
    """Apply keyword overrides; return the new problem and the engine options.

    Accepted keys: any `SimulationSettings` field (``duration=``, ``x0=``, ...);
    whole sections ``trigger=TriggerSettings(...)``, ``observer=...``,
    ``simulation=...``, ``controller_settings=ControllerSettings(...)``; dotted
    fields such as ``"trigger.eta"`` (pass them as ``**{"trigger.eta": 0.1}``); and
    the engine options ``hold`` (``"physical"``/``"channel"``, see `hold_mode`), ``compiled``, ``parameters``,
    ``seed``, ``verify``.

    Parameters
    ----------
    problem : Problem
    overrides : dict
        Key -> value, as passed to `simulate`.

    Returns
    -------
    (Problem, dict)

    Raises
    ------
    InputError
        For an unknown key, naming the allowed ones.
    """
    sections = {name: getattr(problem, name) for name in _SECTIONS}
    options = {}
    sim_fields = {f.name for f in dataclasses.fields(SimulationSettings)}
    for key, value in overrides.items():
        value = _plain(value)
        if key in _ENGINE_OPTIONS:
            options[key] = value
        elif key == "controller_settings":
            sections["controller"] = value
        elif key in ("trigger", "observer", "simulation"):
            if not isinstance(value, _SECTIONS[key]):
                raise InputError(key, f"expected a {_SECTIONS[key].__name__}, got {type(value).__name__}", _ARG)
            sections[key] = value
        elif key in sim_fields:
            sections["simulation"] = dataclasses.replace(sections["simulation"], **{key: value})
        elif "." in key and key.split(".", 1)[0] in _SECTIONS:
            sec, name = key.split(".", 1)
            names = {f.name for f in dataclasses.fields(_SECTIONS[sec])}
            if name not in names:
                raise InputError(key, f"unknown field of [{sec}]; allowed: {', '.join(sorted(names))}", _ARG)
            sections[sec] = dataclasses.replace(sections[sec], **{name: value})
        else:
            allowed = sorted(sim_fields | set(_ENGINE_OPTIONS) | {"trigger", "observer", "simulation", "controller_settings"})
            raise InputError(key, f"unknown override; allowed: {', '.join(allowed)} or a dotted field like 'trigger.eta'", _ARG)
    if all(sections[name] is getattr(problem, name) for name in _SECTIONS):
        return problem, options
    # Every overridden value is checked by the problem-file rules (types, ranges,
    # enumerations), and a changed disturbance is parsed again.
    return revalidate(problem.replace(**sections), _ARG), options


def validate_simulation(problem: Problem, source: Optional[str] = None, record="all") -> SimulationSettings:
    """Check the simulation settings against the plant; raise `InputError` naming the field.

    Every field is checked by its declaration in `symbolic.problem.settings` (types, ranges,
    ``duration >= sample_time``, a delay of whole samples) and its length against the
    plant, exactly as a problem file would be (`symbolic.problem.file.validate_settings`);
    then the run must keep at most `MAX_SAMPLES` samples, in the memory available
    (`ftcontrol.simulation.segments.check_record`, before anything is allocated).

    Parameters
    ----------
    problem : Problem
    source : str, optional
        Where the settings came from (default ``problem.source``), for messages.
    record : {"all", "metrics"} or int
        What the run keeps (`simulate`).
    """
    src = source or problem.source
    s = validate_settings(problem.simulation, problem.plant, src)
    from .layout import record_sizes
    from .segments import check_record

    plant = problem.plant  # the record's rows, without building the loop
    rows = sum(record_sizes(SimpleNamespace(nx=len(plant.states), nu=len(plant.inputs), m=len(plant.channels))).values())
    check_record(record, s.samples, rows, MAX_SAMPLES, src if record == "all" else _ARG)
    return s


# ---------------------------------------------------------------------------- loop
def _is_identity(plant) -> bool:
    v = list(plant.channel_inputs)
    return list(plant.input_map) == v and list(plant.inverse_input_map) == list(plant.inputs) and list(plant.inputs) == v


def _saturation_kind(problem: Problem) -> str:
    # The problem file says "box"; the actuator's own vocabulary is "componentwise".
    kind = problem.simulation.saturation_kind
    if kind == "thrust-tilt" and len(problem.plant.inputs) != 3:
        raise InputError("simulation.saturation_kind", f"'thrust-tilt' needs a 3-vector force input; this plant has {len(problem.plant.inputs)} inputs", problem.source)
    return "componentwise" if kind == "box" else kind


def parameter_symbols(problem: Problem) -> list:
    """Plant parameters in the order of the engine's ``p`` vector (sorted by name).

    Parameters
    ----------
    problem : Problem
    """
    return sorted(problem.plant.parameters, key=str)


def _trigger_spec(problem: Problem, settings) -> TriggerSpec:
    ctrl = problem.controller
    return TriggerSpec.resolve(settings, float(problem.simulation.sample_time), ctrl.gamma1, ctrl.gamma2)


def initial_physical_state(problem: Problem) -> tuple:
    """``simulation.x0`` as a tuple, zeros when it is not set (the `LoopModel.x0` of the problem).

    Parameters
    ----------
    problem : Problem
    """
    x0 = problem.simulation.x0
    return tuple(float(v) for v in x0) if x0 is not None else (0.0,) * len(problem.plant.states)


def build_loop(problem: Problem, controller: str = "proposed", hold: str = "physical") -> LoopModel:
    """Assemble the `LoopModel` of ``problem`` under ``controller`` (no validation here).

    Parameters
    ----------
    problem : Problem
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.
    hold : {"physical", "channel"}
        What the actuator holds (see `ftcontrol.simulation.actuator`); the old
        spellings ``"u"``/``"v"`` warn (`hold_mode`).
    """
    from symbolic.codegen.laws import expr_function
    from symbolic.problem.setup_values import check_problem

    check_problem(problem)  # problems built in Python too: a term singular at the start is refused, not run
    plant = problem.plant
    t = plant.time
    xs, us, ds, vs = list(plant.states), list(plant.inputs), list(plant.disturbances), list(plant.channel_inputs)
    params = parameter_symbols(problem)
    nominal = {k: float(v) for k, v in plant.parameters.items()}
    rhs = expr_function("plant_rhs", list(plant.rhs), {"t": [t], "x": xs, "u": us, "d": ds, "p": params}, output="x_dot")
    lumped = expr_function("lumped", list(plant.lumped_disturbance), {"t": [t], "x": xs, "u": us, "d": ds, "p": params}, output="D")
    dist_exprs = list(problem.disturbance_exprs) or [sp.S.Zero] * len(ds)
    dist = expr_function("disturbance", dist_exprs, {"t": [t], "x": xs}, nominal, output="d")
    phi = expr_function("input_map", list(plant.input_map), {"t": [t], "x": xs, "v": vs}, nominal, output="u")
    phi_inv = expr_function("inverse_input_map", list(plant.inverse_input_map), {"t": [t], "x": xs, "u": us}, nominal, output="v")
    obs = expr_function(
        "observer_terms",
        {"x_n": [ch.states[-1] for ch in plant.channels], "f_n": [ch.f[-1] for ch in plant.channels], "g_n": [ch.g[-1] for ch in plant.channels]},
        {"t": [t], "x": xs}, nominal,
    )
    parts = build_controller(problem, controller)
    s = problem.simulation
    dt = float(s.sample_time)
    act = ActuatorSettings(hold=hold_mode(hold, "build_loop() argument"), delay_samples=int(round(s.delay / dt)), saturation=tuple(s.saturation) if s.saturation else None,
                           saturation_kind=_saturation_kind(problem), tilt_limit=s.tilt_limit)
    return LoopModel(
        name=problem.name, rhs=rhs, disturbance=dist, input_map=phi, inverse_input_map=phi_inv, law=parts.law,
        observer_terms=obs, lumped=lumped, observer=parts.observer,
        trigger=_trigger_spec(problem, parts.trigger), actuator=act, sample_time=dt,
        substeps=int(s.substeps), integrator=s.integrator, divergence_bound=float(s.divergence_bound),
        x0=initial_physical_state(problem), p0=tuple(float(plant.parameters[q]) for q in params),
        c_init=parts.c_init, identity_map=_is_identity(plant),
    )


_PLANT_TEXT: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _plant_text(plant) -> str:
    """Printed dynamics of a plant, memoised per plant object (printing is the slow part)."""
    text = _PLANT_TEXT.get(plant)
    if text is None:
        parts = (plant.rhs, plant.input_map, plant.inverse_input_map, plant.lumped_disturbance)
        text = repr(plant) + "|".join(str(e) for group in parts for e in group) + repr(sorted((str(k), v) for k, v in plant.parameters.items()))
        _PLANT_TEXT[plant] = text
    return text


def problem_hash(problem: Problem, structure: bool = False) -> str:
    """SHA-256 of the problem's canonical content: dynamics, references and all settings.

    Parameters
    ----------
    problem : Problem
    structure : bool
        Leave out the runtime gains (`ftcontrol.simulation.runtime.structure_payload`):
        equal for problems that one compiled loop simulates.

    Returns
    -------
    str
        64 hexadecimal digits; equal for problems that simulate identically.
    """
    sections = {k: dataclasses.asdict(getattr(problem, k)) for k in _SECTIONS}
    payload = {
        "plant": _plant_text(problem.plant),
        "channels": [(repr(ch), [str(e) for e in (*ch.f, *ch.g)]) for ch in problem.plant.channels],
        "references": [str(r) for r in problem.references], "disturbance": [str(d) for d in problem.disturbance_exprs],
        **(structure_payload(sections) if structure else sections),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def engine_for(problem: Problem, controller: str = "proposed", hold: str = "physical", compiled: bool = True, digest: Optional[str] = None) -> Engine:
    """The (process-cached) engine of a problem + controller + hold mode.

    Parameters
    ----------
    problem : Problem
    controller : str
    hold : {"physical", "channel"} (old spellings ``"u"``/``"v"`` warn)
    compiled : bool
        Compile to C (default) or use the CasADi VM.
    digest : str, optional
        Accepted for older callers; the cache keys on the structure hash.

    Returns
    -------
    Engine
        Bound to ``problem``'s runtime gains and initial state. Problems that differ
        only in them (`ftcontrol.simulation.runtime`: a sweep over ``trigger.eta``,
        another ``simulation.x0``) share one compiled engine: the loop is derived and
        compiled once. The compiled and the VM engine of one loop share its
        `LoopModel` (derived once).
    """
    hold = hold_mode(hold, "engine_for() argument")
    structure = (problem_hash(problem, structure=True), controller, hold)
    key = structure + (compiled,)
    eng = _ENGINES.get(key)
    if eng is None:
        twin = _ENGINES.get(structure + (not compiled,))  # same loop on the other engine: derived once
        model = build_loop(problem, controller, hold) if twin is None else twin.model
        eng = Engine(model, problem.simulation.samples, compiled=compiled)
        if len(_ENGINES) > 32:
            _ENGINES.pop(next(iter(_ENGINES)))
        _ENGINES[key] = eng
        if twin is None:
            return eng
        # The twin's model carries the runtime gains and x0 of the problem that built it,
        # not this one's: bind this problem's values as for any cached engine.
    scheme = SCHEMES[controller]
    return eng.rebind(dataclasses.replace(eng.model, trigger=_trigger_spec(problem, scheme.trigger_for(problem)),
                                          observer=scheme.observer_for(problem), x0=initial_physical_state(problem)))


# ---------------------------------------------------------------------------- result
def _verdict(problem: Problem, controller: str, result: SimulationResult, nominal: bool, model: LoopModel) -> str:
    """The verdict line of `ftcontrol.check` on the loop that ran (``ftcontrol check``'s verdict).

    ``nominal``: the run is the problem's own nominal loop (nominal parameters, the
    default hold and vector math, every tick recorded, compiled), so it is the
    nominal run of check's S2.run and is summarised instead of run again; any other
    run leaves check to make (or read from its cache) the nominal run itself.
    """
    from ..checking import check, verdict_line
    from ..loop_evidence import loop_evidence

    return verdict_line(check(problem, controller=controller, sampled=loop_evidence(problem, controller, result=result if nominal else None, model=model)))


def simulate(problem: Problem, controller: str = "proposed", **overrides) -> SimulationResult:
    """Simulate the sampled-data closed loop of ``problem`` under a named controller.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        E.g. ``ftcontrol.load_problem("manipulator")``.
    controller : str
        One of `ftcontrol.controllers.CONTROLLERS`.
    **overrides
        See `apply_overrides`: ``duration=``, ``sample_time=``, ``x0=``,
        ``delay=``, ``trigger=TriggerSettings(...)``, ``**{"trigger.eta": 0.1}``,
        ``hold="channel"``, ``compiled=False``, ``parameters=[...]`` (true plant
        parameters, in the order of `parameter_symbols`), ``seed=``,
        ``record="all"`` (default), ``record=k`` (keep ticks ``0, k, 2k, ...``;
        the metrics still come from every tick) or ``record="metrics"`` (keep
        no samples), ``vector_math="libmvec"`` (default: glibc's vector ``sin``,
        ``cos``, ``pow``, the arithmetic of `monte_carlo`, so a run equals its
        Monte Carlo row bit for bit) or ``"exact"`` (scalar libm).

    Returns
    -------
    SimulationResult
        With ``status`` ``"ok"``, ``"diverged"`` or ``"non-finite"``; a faulty run
        keeps its trajectory up to the last healthy tick.

    Raises
    ------
    InputError
        Bad settings (the message names the dotted field) or an unknown controller.
    """
    check_controller_name(controller)
    problem, opts = apply_overrides(problem, overrides)
    record = opts.get("record", "all")
    validate_simulation(problem, record=record)
    vector_math = opts.get("vector_math", "libmvec")
    if vector_math not in ("libmvec", "exact"):
        raise InputError("vector_math", f"must be 'libmvec' (default) or 'exact' (scalar libm), got {vector_math!r}", _ARG)
    hold = hold_mode(opts.get("hold", "physical"))
    digest = problem_hash(problem)
    eng = engine_for(problem, controller, hold, bool(opts.get("compiled", True)), digest)
    model = eng.model
    p = opts.get("parameters")
    if p is not None:
        p = np.asarray(p, dtype=float).reshape(-1)
        if p.size != len(model.p0) or not np.all(np.isfinite(p)):
            names = ", ".join(map(str, parameter_symbols(problem)))
            raise InputError("parameters", f"needs {len(model.p0)} finite numbers ({names})", _ARG)
    from .layout import record_slices
    from .segments import first_tick_at, record_every
    from .summaries import StreamSummary

    s = problem.simulation
    summary = None if record == "all" else StreamSummary(record_slices(model), float(s.settle_band),
                                                         first_tick_at(s.metrics_from, model.sample_time))
    rec = eng.run(s.x0, p, record=record, vector_math=vector_math, summary=summary)
    math = eng.kernel(vector_math).math
    res = make_result(problem, controller, model, rec, seed=opts.get("seed"), digest=digest, parameters=p, info={"hold": hold, "compiled": eng.compiled,
                      "verification": None, "trigger": dataclasses.asdict(eng.model.trigger.settings), "vector_math": math},
                      summary=summary, every=record_every(record))
    if opts.get("verify", True):
        nominal = p is None and hold == "physical" and record == "all" and vector_math == "libmvec" and eng.compiled
        res.info["verification"] = _verdict(problem, controller, res, nominal, model)
    return res


def make_result(problem: Problem, controller: str, model: LoopModel, rec: dict, seed=None, info=None, digest: Optional[str] = None,
                parameters=None, summary=None, every: int = 1) -> SimulationResult:
    """Label an engine record; cut it at the first fault.

    Parameters
    ----------
    problem : Problem
    controller : str
    model : LoopModel
    rec : dict
        The record of `Engine.run`.
    seed : int, optional
    info : dict, optional
        Extra metadata.
    digest : str, optional
        `problem_hash` of ``problem``, if already computed.
    parameters : array_like, optional
        The plant parameters the run used (default ``model.p0``); a fault is
        diagnosed by replaying the run (`ftcontrol.simulation.faults.diagnose`).
    summary : StreamSummary, optional
        Every tick's summary, for a record thinned to every ``every``-th tick (or
        dropped, ``every = 0``); its metrics go to ``info["metrics"]``.
    every : int
        Ticks per kept sample (1: the whole record).
    """
    from .summaries import stream_metrics

    slices = None
    if every == 1:
        N = rec["x"].shape[1]
        j, code = first_fault(rec)
        first = rec
    else:
        N, j, code = summary.samples, summary.fault_index, summary.fault_code
        j = None if j < 0 else j
        from .layout import record_slices

        slices = record_slices(model)
        first = {"x": summary.first_row[slices["x"]][:, None]}  # the diagnosis replays from x0
    status, message, when = "ok", "completed", None
    keep = N
    if j is not None:
        status, message, when = diagnose(problem, model, first, j, code, parameters)
        keep = j if code == 2 else j + 1
    info = dict(info or {})
    step = max(every, 1)
    kept = 0 if every == 0 else -(-keep // step)
    if slices is not None:
        info["metrics"] = stream_metrics(summary, model.sample_time, status, every)
    plant = problem.plant
    cut = {k: v[:, :kept] for k, v in rec.items()}
    time = np.arange(kept) * step * model.sample_time
    from .plots import rate_unit

    out_units = [plant.state_units[idx[0]] if plant.state_units else "" for idx in plant.channel_state_index]
    # D_j enters the derivative of the channel's last state (strict-feedback form), so it has that rate's unit
    dist_units = [rate_unit(plant.state_units[idx[-1]]) if plant.state_units else "" for idx in plant.channel_state_index]
    return SimulationResult(
        time=time, states=cut["x"], inputs=cut["u"], u_star=cut["u_star"], dhat=cut["dhat"], disturbance=cut["D"],
        theta=cut["theta"], events=cut["event"] > 0.5, e1=cut["e1"],
        state_labels=[str(s) for s in plant.states], input_labels=[str(u) for u in plant.inputs],
        channel_labels=[ch.name for ch in plant.channels], state_units=list(plant.state_units), input_units=list(plant.input_units),
        output_units=out_units, disturbance_units=dist_units, status=status, message=message, status_time=when, sample_time=model.sample_time,
        settle_band=problem.simulation.settle_band, metrics_from=problem.simulation.metrics_from, planned_samples=N,
        name=problem.name, controller=controller, problem_hash=digest or problem_hash(problem), seed=seed, info=info,
    )


__all__ = ["simulate", "hold_mode", "HOLD_MODES", "apply_overrides", "validate_simulation", "build_loop", "engine_for", "make_result", "problem_hash", "parameter_symbols",
           "initial_physical_state"]

