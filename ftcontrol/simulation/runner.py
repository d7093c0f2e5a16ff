"""`Engine`: a loop model compiled into a run of ``samples`` ticks, and its entry points.

A single run is the one-tick sample step of `ftcontrol.simulation.tick.build_step`
compiled once per loop into a segment kernel and called segment by segment
(`ftcontrol.simulation.segments`: bounded memory, ``record=`` thinning, Ctrl-C
answered between segments); batches of summaries are lock-step lanes
(`ftcontrol.simulation.lockstep`, `ftcontrol.simulation.simd`). Both use the same
arithmetic (`ftcontrol.simulation.simd.resolve_vector_math`). There is no per-step
Python on either path.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Optional, Sequence

import casadi as ca
import numpy as np

from .cache import compile_loop
from .layout import StateLayout, record_sizes
from .lockstep import build_lockstep, build_summary_run, summarise, summary_rows
from .model import LoopModel
from .runtime import gain_names, gain_values
from .tick import build_step


def initial_state(model: LoopModel, x0: Optional[Sequence[float]] = None, p: Optional[Sequence[float]] = None) -> np.ndarray:
    """The engine state at ``t = 0`` (``xi(0) = x_n(0)``, ``Dhat(0) = 0``, ``theta(0) = theta0``).

    Parameters
    ----------
    model : LoopModel
    x0 : sequence of float, optional
        Physical initial state (default ``model.x0``).
    p : sequence of float, optional
        Plant parameters (default ``model.p0``).

    Returns
    -------
    numpy.ndarray
    """
    lay = StateLayout.of(model)
    sl = lay.slices()
    z = np.zeros(lay.size)
    x0 = np.asarray(model.x0 if x0 is None else x0, dtype=float).reshape(-1)
    z[sl["x"]] = x0
    x_n = np.asarray(model.observer_terms(0.0, x0)[0]).reshape(-1)
    z[sl["xi"]] = x_n
    z[sl["theta"]] = model.trigger.rule.theta0(model.trigger.settings)
    z[sl["k_last"]] = -1e9
    if model.c_init is not None:
        z[sl["c"]] = np.asarray(model.c_init(x0), dtype=float).reshape(-1)
    z[sl["p"]] = np.asarray(model.p0 if p is None else p, dtype=float)
    z[sl["gains"]] = gain_values(model)
    return z


def build_run(step: ca.Function, samples: int, state_size: int) -> ca.Function:
    """``run(z0) -> Y``: ``samples`` steps by ``mapaccum``, ``Y`` one column per tick.

    Parameters
    ----------
    step : casadi.Function
        The sample step of `build_step`.
    samples : int
        Number of ticks ``N``.
    state_size : int
        Length of ``z``.
    """
    acc = step.mapaccum("all_samples", samples)
    z0 = ca.MX.sym("z0", state_size)
    grid = ca.DM(np.arange(samples, dtype=float)).T
    _, y = acc(z0, grid)
    return ca.Function("run", [z0], [y], ["z0"], ["y"])


def _summary_key(lanes: int, band: float, vector_math: Optional[str], reduce_from: Optional[int]) -> tuple:
    """Cache key of a compiled summary group function (`Engine.summary_function`)."""
    return (int(lanes), float(band)) + ((vector_math, reduce_from) if vector_math else ())


def _evaluate(fn: ca.Function, Z0: np.ndarray, out: np.ndarray, switch) -> None:
    """One call of ``fn`` from ``Z0`` into ``out`` (NumPy memory, no copies); Ctrl-C through ``switch``."""
    from .interrupt import call_interruptibly

    buf, evaluate = fn.buffer()
    buf.set_arg(0, memoryview(Z0))
    buf.set_res(0, memoryview(out))
    try:
        call_interruptibly(evaluate, switch)
    finally:
        del buf, evaluate  # not left to a KeyboardInterrupt's traceback, to outlive fn at exit


@dataclass(eq=False)
class Engine:
    """A loop model turned into a runnable, compiled simulation of ``samples`` ticks.

    Parameters
    ----------
    model : LoopModel
    samples : int
        Number of controller ticks ``N``.
    compiled : bool
        Compile to C (default); ``False`` uses the CasADi VM.

    Examples
    --------
    ``Engine(model, 10000).run()`` returns a dict of arrays, one column per tick.
    """

    model: LoopModel
    samples: int
    compiled: bool = True
    step: ca.Function = field(init=False)
    _summary: dict = field(init=False, default_factory=dict, repr=False)
    _stops: dict = field(init=False, default_factory=dict, repr=False)  # summary key -> KernelInterrupt of its SIMD kernel

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise ValueError("an engine needs at least one sample")
        self.layout = StateLayout.of(self.model)
        self.step = build_step(self.model)
        # The run is compiled lazily, per arithmetic, as a segment kernel that does not
        # depend on `samples` (`kernel`); a whole-run mapaccum is never built here.

    def rebind(self, model: LoopModel) -> "Engine":
        """This engine's compiled functions run with ``model``'s runtime gains and initial ``theta``.

        Parameters
        ----------
        model : LoopModel
            The same loop as ``self.model`` up to the runtime gains
            (`ftcontrol.simulation.runtime`): same structure, other values.

        Returns
        -------
        Engine
            A copy sharing the compiled run and summary functions (nothing is
            rebuilt or compiled); its `run` and `summaries` start from ``model``.

        Raises
        ------
        ValueError
            If ``model`` differs in its gains' names or its state layout.
        """
        if gain_names(model) != gain_names(self.model) or StateLayout.of(model) != self.layout:
            raise ValueError("rebind() needs the same loop structure (state layout and runtime gains)")
        other = copy.copy(self)
        other.model = model
        return other

    def summary_function(self, lanes: int, band: float, groups: int = 1, threads: int = 1,
                         vector_math: Optional[str] = None, reduce_from: Optional[int] = None) -> ca.Function:
        """The compiled lock-step summary run, mapped over ``groups`` groups.

        Parameters
        ----------
        lanes : int
            Runs per lock-step group (`build_lockstep`).
        band : float
            Settling band.
        groups : int
            Groups per call (CasADi ``map``; input ``(nz, lanes * groups)``).
        threads : int
            Threads of the map (``"thread"`` parallelization when > 1).
        vector_math : {None, "exact", "libmvec"}
            None: CasADi's scalar C for the ``lanes`` runs (time-only signals shared
            by CSE). Otherwise the SIMD rewrite of `ftcontrol.simulation.simd` (one vector
            instruction per ``lanes`` = 4 (AVX2) or 8 (AVX-512) runs): ``"exact"``
            keeps scalar libm per lane (bit-identical to None), ``"libmvec"`` uses
            glibc's vector sin/cos/pow (within 4 ulp per call, about 3x faster on
            the manipulator; event-triggered runs then differ from `run` wherever
            an ulp tips a trigger decision). Falls back to None, with a
            `RuntimeWarning`, where the CPU or compiler cannot take it.
        reduce_from : int, optional
            SIMD lanes only: reduce the run summaries in the kernel (RMS window
            from this tick; `ftcontrol.simulation.simd.reduced_summary`), so the
            output is ``(reduced_rows(m, nu), lanes)`` per group instead of every tick's signals.

        The compiled group function is cached per ``(lanes, band, vector_math)`` (and
        its C on disk by content hash); the maps around it cost nothing to build.
        """
        if vector_math not in (None, "exact", "libmvec"):
            raise ValueError(f"vector_math must be None, 'exact' or 'libmvec', not {vector_math!r}")
        key = _summary_key(lanes, band, vector_math, reduce_from)
        base = self._summary.get(key)
        if base is None and vector_math and self.compiled:
            from .interrupt import KernelInterrupt
            from .simd import Unsupported, simd_library

            try:
                library = simd_library(self.step, self.model, int(lanes), float(band), self.samples, vector_math, reduce_from)
                base = self._summary[key] = ca.external("summary_run", str(library))
                self._stops[key] = KernelInterrupt(library)
            except Unsupported as exc:
                import warnings

                warnings.warn(f"SIMD lanes unavailable ({exc}); using scalar compiled lanes", RuntimeWarning, stacklevel=2)
        if base is None:
            run = build_summary_run(build_lockstep(self.step, self.model, int(lanes), float(band)), self.samples)
            base = self._summary[key] = compile_loop(run, self.compiled)
        if groups == 1:
            return base
        mkey = key + (int(groups), int(threads))
        mapped = self._summary.get(mkey)
        if mapped is None:
            mapped = base.map(int(groups), "thread", int(threads)) if threads > 1 else base.map(int(groups))
            if len(self._summary) > 64:  # chunk sizes vary at most at the tail; keep the cache small anyway
                self._summary = {k: v for k, v in self._summary.items() if len(k) <= 4}
            self._summary[mkey] = mapped
        return mapped

    def summaries(self, x0s: np.ndarray, ps: Optional[np.ndarray] = None, *, band: float, metrics_from: float,
                  lanes: int = 4, threads: int = 1, vector_math: Optional[str] = None) -> dict:
        """Simulate a batch and return per-run summaries only (no trajectories).

        Parameters
        ----------
        x0s : array_like, shape (B, nx)
            One initial state per row.
        ps : array_like, shape (B, np), optional
            One parameter vector per row (default ``model.p0``).
        band : float
            Settling band (``simulation.settle_band``).
        metrics_from : float
            Start of the RMS window, in seconds.
        lanes : int
            Runs advanced in lock-step by one compiled group function (time-only
            signals shared across the lanes; `build_lockstep`).
        threads : int
            CasADi ``map`` threads over the groups.
        vector_math : {None, "exact", "libmvec"}
            Scalar or SIMD lanes (`summary_function`).

        Returns
        -------
        dict
            As `summarise`, each array over the ``B`` runs in input order.

        Notes
        -----
        The initial states go in and the summary signals come out through
        `casadi.Function.buffer` (NumPy memory handed to the compiled code: no
        copies); both arrays are locals that outlive every ``evaluate`` call.
        The last group is padded with copies of the last run, whose rows are dropped.
        A Ctrl-C is answered while the compiled code runs: a SIMD kernel stops at
        its next check (`ftcontrol.simulation.interrupt`), CasADi's scalar lanes at
        the end of a call of one group per thread.
        """
        x0s = np.atleast_2d(np.asarray(x0s, dtype=float))
        B = x0s.shape[0]
        if B == 0:
            raise ValueError("summaries() needs at least one run")
        if ps is None:
            ps = np.tile(np.asarray(self.model.p0, dtype=float), (B, 1))
        ps = np.atleast_2d(np.asarray(ps, dtype=float))
        # SIMD lanes keep their width (the vector ISA fixes it); scalar lanes shrink to B.
        L = max(1, int(lanes)) if vector_math else max(1, min(int(lanes), B))
        G = -(-B // L)
        Z0 = np.empty((G * L, self.layout.size))  # row-major (runs, nz) == column-major (nz, runs)
        for b in range(B):
            Z0[b] = initial_state(self.model, x0s[b], ps[b] if ps.shape[1] else None)
        Z0[B:] = Z0[B - 1]
        from .segments import first_tick_at
        from .simd import reduced_rows, reduced_summary

        m, N, first = self.model.m, self.samples, first_tick_at(metrics_from, self.model.sample_time)
        # SIMD lanes reduce the summaries in the kernel (no per-tick output); the scalar
        # lanes (and a SIMD fallback to them) return every tick's signals for `summarise`.
        reduce_from, T = (first if vector_math else None), max(1, int(threads))
        rows = reduced_rows(m, self.model.nu)
        reduced = self.summary_function(L, band, 1, 1, vector_math, reduce_from).size1_out(0) == rows
        switch = self._stops.get(_summary_key(L, band, vector_math, reduce_from))
        out = np.empty((G * L, rows)) if reduced else np.empty((G, N, L, summary_rows(self.model)))
        # A SIMD kernel stops by itself on Ctrl-C, so it takes every group in one call; the
        # scalar lanes cannot be stopped, so each of their calls runs one group per thread.
        per_call = G if switch is not None else min(T, G)
        for g0 in range(0, G, per_call):
            g1 = min(G, g0 + per_call)
            fn = self.summary_function(L, band, g1 - g0, min(T, g1 - g0), vector_math, reduce_from)
            _evaluate(fn, Z0[g0 * L : g1 * L], out[g0 * L : g1 * L] if reduced else out[g0:g1], switch)
        if reduced:
            return reduced_summary(out[:B], N, first, m)
        parts = [summarise(out[g], self.model.sample_time, metrics_from, self.model.m) for g in range(G)]
        merged = {name: np.concatenate([p[name] for p in parts])[:B] for name in parts[0] if name != "ticks_after"}
        merged["ticks_after"] = parts[0]["ticks_after"]
        return merged

    def _unpack(self, y: np.ndarray) -> dict:
        out, k = {}, 0
        for name, n in record_sizes(self.model).items():
            out[name] = y[k : k + n, :]
            k += n
        return out

    def kernel(self, vector_math: str = "libmvec"):
        """The compiled segment kernel for ``vector_math`` (`ftcontrol.simulation.segments`), cached.

        Parameters
        ----------
        vector_math : {"libmvec", "exact"}
            Resolved by `ftcontrol.simulation.simd.resolve_vector_math`, as the batch
            path is, so a run equals its Monte Carlo row.
        """
        from .segments import compile_segment_kernel
        from .simd import resolve_vector_math

        math, lanes = resolve_vector_math(vector_math) if self.compiled else ("exact", 4)
        key = ("segment", math, lanes)
        kern = self._summary.get(key)
        if kern is None:
            kern = self._summary[key] = compile_segment_kernel(self.step, math, lanes, self.compiled)
        return kern

    def run(self, x0: Optional[Sequence[float]] = None, p: Optional[Sequence[float]] = None, *, record="all",
            vector_math: str = "libmvec", summary=None) -> dict:
        """Simulate once, in segments (`ftcontrol.simulation.segments.run_segments`).

        Parameters
        ----------
        x0 : sequence of float, optional
            Physical initial state (default ``model.x0``).
        p : sequence of float, optional
            True plant parameters (default ``model.p0``).
        record : {"all", "metrics"} or int
            Keep every tick, every ``k``-th tick (``0, k, 2k, ...``) or none.
        vector_math : {"libmvec", "exact"}
            Arithmetic of ``sin``, ``cos``, ``pow`` (`Engine.kernel`).
        summary : StreamSummary, optional
            Fed every tick (needed to thin or drop the record and still know the
            events, settling and first fault).

        Returns
        -------
        dict
            The per-sample record, arrays shaped ``(rows, kept)`` (see `RECORD`).
        """
        from .segments import record_every, run_segments

        every = record_every(record)
        if every != 1 and summary is None:
            raise ValueError("a thinned record needs a StreamSummary to keep the run's events and faults")
        z0 = np.ascontiguousarray(initial_state(self.model, x0, p), dtype=float)
        out = run_segments(self.kernel(vector_math), z0, self.samples, every, summary)
        return self._unpack(out.T)

    def run_batch(self, x0s: np.ndarray, ps: Optional[np.ndarray] = None, vector_math: str = "libmvec") -> list:
        """Simulate a batch of initial states and parameters, one `run` each.

        Parameters
        ----------
        x0s : array_like, shape (B, nx)
            One initial state per row.
        ps : array_like, shape (B, np), optional
            One parameter vector per row (default ``model.p0`` for all).
        vector_math : {"libmvec", "exact"}

        Returns
        -------
        list of dict
            One record per row, as `run` returns.
        """
        x0s = np.atleast_2d(np.asarray(x0s, dtype=float))
        B = x0s.shape[0]
        if ps is None:
            ps = np.tile(np.asarray(self.model.p0, dtype=float), (B, 1))
        return [self.run(x0s[b], ps[b], vector_math=vector_math) for b in range(B)]


def first_fault(record: dict) -> tuple:
    """``(index, code)`` of the first faulty tick, or ``(None, 0)``.

    Parameters
    ----------
    record : dict
        A record from `Engine.run` (uses ``record["fault"]``).
    """
    codes = record["fault"][0]
    bad = np.flatnonzero(codes != 0)
    if bad.size == 0:
        return None, 0
    return int(bad[0]), int(codes[bad[0]])



__all__ = ["Engine", "build_run", "initial_state", "first_fault"]
