"""Ablations: for each difference between the paper and ftcontrol, the run that isolates its cause.

Every reproduction report explains a gap by a *measured* cause. A `Variant` changes
one modelling choice of the shipped problem (our patch of ``sig``, the trigger's
error units, the coupling, the observer's input, the quadrotor's tilt limit, the
theta sign) and is run with everything else equal; its metrics beside the baseline's
say how much of a difference that choice accounts for.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

from symbolic.errors import InputError

from .artefacts import fmt, progress
from .runs import run


@dataclass(frozen=True)
class Variant:
    """One ablation run.

    Attributes
    ----------
    difference : str
        The difference between the paper and ftcontrol it isolates.
    label : str
        What the run does, in a few words.
    overrides : dict
        `ftcontrol.simulate` overrides of the shipped problem.
    controller : str
        Controller name (``proposed`` unless the difference concerns another law).
    """

    difference: str
    label: str
    overrides: dict = field(default_factory=dict)
    controller: str = "proposed"

    @property
    def key(self) -> str:
        """A unique name: controller and overrides."""
        ov = ",".join(f"{k}={v}" for k, v in sorted(self.overrides.items()))
        return f"{self.controller}[{ov}]" if ov else self.controller


BASELINE = "ours (shipped problem)"

#: Manipulator (Sections 6.1-6.3): the choices that move settling, events, RMS and chattering.
MANIPULATOR = (
    Variant(BASELINE, "proposed as shipped: patch 0.02, channel units, standard coupling, observer fed the applied input"),
    Variant("patch of sig (errata R5)", "smaller patch, varpi = 0.005", {"controller.patch_width": 0.005}),
    Variant("patch of sig (errata R5)", "raw sig, as the paper (no patch)", {"controller.singularity": "raw"}),
    Variant("trigger error units", "hold error in torque units, Phi(v_held) - Phi(u*)", {"trigger.error_units": "physical"}),
    Variant("coupling (errata C1)", "paper coupling (no -e_{i-1} terms)", {"controller.coupling": "paper"}),
    Variant("observer input (errata R2)", "FTDO fed the unsaturated command u*", {"observer.input": "commanded"}),
    Variant(BASELINE, "ft-cont as shipped", {}, "ft-cont"),
    Variant("observer input (errata R2)", "ft-cont, FTDO fed the unsaturated command u*", {"observer.input": "commanded"}, "ft-cont"),
    Variant("theta sign (errata D1, D2)", "the paper's Eq. (28) sign", {"trigger.sign": "paper"}),
)

#: Quadrotor (Section 6.4).
QUADROTOR = (
    Variant(BASELINE, "proposed as shipped: thrust <= 35 N and tilt within +-0.4 rad"),
    Variant("tilt limit", "thrust-norm limit only (no tilt limit)", {"saturation_kind": "norm"}),
    Variant("patch of sig (errata R5)", "raw sig, as the paper (no patch)", {"controller.singularity": "raw"}),
    Variant("coupling (errata C1)", "paper coupling (no -e_{i-1} terms)", {"controller.coupling": "paper"}),
    Variant("observer input (errata R2)", "FTDO fed the unsaturated command u*", {"observer.input": "commanded"}),
    Variant("trigger error units", "hold error in force units", {"trigger.error_units": "physical"}),
)

#: Delay study (Table 6): does the event budget stay stable under delay without the patch?
DELAY_LAWS = (
    Variant(BASELINE, "patched sig (varpi = 0.02)"),
    Variant("patch of sig (errata R5)", "raw sig, as the paper", {"controller.singularity": "raw"}),
)

#: Columns of the ablation table.
HEADER = ("difference isolated", "variant", "settings", "settling [s]", "worst-channel RMS e1, t >= metrics_from [{u}]",
          "events", "largest control TV [{iu}/s]", "events vs ours [%]", "settling vs ours [s]")


def header(unit: str, input_unit: str) -> tuple:
    """`HEADER` with the output and input units filled in.

    Parameters
    ----------
    unit, input_unit : str
        Output and input units.
    """
    return tuple(h.format(u=unit, iu=input_unit) for h in HEADER)


def summary(result) -> dict:
    """The numbers an ablation row shows, from one run's metrics.

    Parameters
    ----------
    result : SimulationResult
    """
    m = result.metrics()
    tv = [v for v in m["control_tv"] if v is not None]
    rms = [v for v in m["rms_error_after"] if v is not None]
    status = m["status"] if result.status_time is None else f"{m['status']} at t = {fmt(result.status_time)} s"
    return {"settling_time": m["settling_time"], "rms_after": max(rms) if rms else None,
            "events": m["events"], "control_tv": max(tv) if tv else None, "status": status}


def ablate(problem, variants: Sequence[Variant], duration: float, compiled: Optional[bool] = None,
           show: bool = False, **common) -> dict:
    """Run every variant on ``problem``; return ``{variant.key: summary}``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The shipped problem.
    variants : sequence of Variant
    duration : float
        Simulated time of each run, in seconds.
    compiled : bool, optional
        Passed to `ftcontrol.simulate` (``False`` skips the C compile of each new
        variant, for short runs).
    show : bool
        Progress bar.
    **common
        Overrides applied to every run (e.g. ``delay=``).
    """
    out = {}
    extra = {} if compiled is None else {"compiled": compiled}
    for v in progress(variants, len(variants), "ablations", show):
        try:
            r, _ = run(problem, v.controller, duration=duration, **common, **extra, **v.overrides)
        except InputError as err:
            if err.field != "u_star":
                raise
            # A variant whose law is not finite where the run starts (the paper-literal
            # raw law at e_1(0) = 0) is refused at set-up; that refusal is its result.
            out[v.key] = refused(err)
            continue
        out[v.key] = summary(r)
    return out


def refused(err: InputError) -> dict:
    """The summary of a variant the set-up check refused (no run, no numbers).

    Parameters
    ----------
    err : symbolic.errors.InputError
        The refusal, naming ``u_star``.
    """
    return {"settling_time": None, "rms_after": None, "events": None, "control_tv": None,
            "status": "refused at set-up: u* is not finite at x0"}


def rows(variants: Sequence[Variant], data: dict) -> list[tuple]:
    """Table rows: each variant beside the baseline run of the same controller.

    Parameters
    ----------
    variants : sequence of Variant
    data : dict
        `ablate`'s result.
    """
    out = []
    for v in variants:
        d, base = data[v.key], data[v.controller]
        ev = 100.0 * (d["events"] / base["events"] - 1.0) if base["events"] and d["status"] == "ok" else None
        ds = d["settling_time"] - base["settling_time"] if d["settling_time"] is not None and base["settling_time"] is not None else None
        settings = ", ".join(f"{k} = {val}" for k, val in v.overrides.items()) or "-"
        label = f"{v.controller}: {v.label}" + ("" if d["status"] == "ok" else f" ({d['status']})")
        out.append((v.difference, label, settings, d["settling_time"], d["rms_after"], d["events"], d["control_tv"], ev, ds))
    return out


def value(data: dict, controller: str, key: str, **overrides):
    """One number of an ablation run, for the reason column (``None`` if not run).

    Parameters
    ----------
    data : dict
        `ablate`'s result.
    controller : str
    key : str
        A key of `summary`.
    **overrides
        The variant's overrides (dotted names as keyword strings via ``**{...}``).
    """
    v = Variant("", "", dict(overrides), controller)
    d = data.get(v.key)
    return None if d is None else d[key]


def cause(data: dict, controller: str, key: str, unit: str, **overrides) -> str:
    """``"<value><unit>"`` of an ablation run, or ``"n/a"``.

    Parameters
    ----------
    data : dict
    controller, key : str
    unit : str
        Appended to the number (e.g. ``" s"``).
    **overrides
        The variant's overrides.
    """
    x = value(data, controller, key, **overrides)
    return "n/a" if x is None else f"{fmt(x)}{unit}"


__all__ = ["Variant", "BASELINE", "MANIPULATOR", "QUADROTOR", "DELAY_LAWS", "HEADER", "header", "summary", "ablate", "rows",
           "value", "cause"]
