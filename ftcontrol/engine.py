"""The sampled-data closed loop as ONE CasADi sample-step Function, iterated by ``mapaccum``.

The step implements one controller tick of `docs/timing.md`:

    measure -> observer -> u* -> trigger -> hold -> delay -> saturate
            -> integrate the plant over one sample (RK4, ``substeps``, ZOH) -> theta

and the whole run is ``step.mapaccum(N)`` (the pattern of CasADi's ``sysid.py``
example), compiled to C once per loop (`symbolic.compiler.compile_function`, cached
by the content hash of the generated C) or run on the CasADi VM when no compiler
exists. There is no per-step Python on this path.

Engine state ``z`` (one column, carried from tick to tick)::

    x (nx) | xi (m) | Dhat (m) | theta (m) | v_held (m) | u_cmd (nu) | k_last (m)
    | FIFO (d * width) | c (nc) | p (np) | started (1) | dead (1)

``c`` are controller-internal states (command filters), ``p`` plant parameters
(constant, carried so that `Engine.run_batch` can map over them), ``dead`` latches
the first fault: from then on the state is frozen, so a diverging plant costs no
more than a healthy one and never produces a hang; the Python side cuts the
trajectory at the first fault.

Per-sample record ``y`` (kept small): ``x, u_applied, u*, Dhat, theta, event, e1,
D, fault, clipped`` (see `RECORD`).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import stat
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import casadi as ca
import numpy as np

from .actuator import ActuatorSettings, all_finite, delay_fifo
from .observer import ObserverGains, ftdo_euler_step
from .triggers import TriggerSpec, theta_step, wants_event

#: Fault codes written per sample (0 = healthy).
FAULTS = {
    1: "disturbance",
    2: "control",
    3: "state",
    4: "bound",
    5: "internal",
}

#: Field name -> (which size) of the per-sample record, in order.
RECORD = ("x", "u", "u_star", "dhat", "theta", "event", "e1", "D", "fault", "clipped")


@dataclass(frozen=True, eq=False)
class LoopModel:
    """Everything the engine needs, as CasADi Functions and numbers.

    Attributes
    ----------
    name : str
    rhs : casadi.Function
        ``(t, x, u, d, p) -> x'``: the true plant ``F``.
    disturbance : casadi.Function
        ``(t, x) -> d``: the physical disturbance signals.
    input_map, inverse_input_map : casadi.Function
        ``(t, x, v) -> u`` and ``(t, x, u) -> v`` (``Phi`` and ``Phi^{-1}``).
    law : casadi.Function
        ``(t, x, dhat, c) -> (u*, e1, e_n, c')`` for all channels stacked.
    observer_terms : casadi.Function
        ``(t, x) -> (x_n, f_n, g_n)`` of every channel's last equation.
    lumped : casadi.Function or None
        ``(t, x, u, d, p) -> D``: the true lumped disturbance (for metrics only).
    observer : ObserverGains
    trigger : TriggerSpec
    actuator : ActuatorSettings
    sample_time : float
    substeps : int
    divergence_bound : float
    x0, p0 : tuple of float
        Default initial state and plant parameters.
    c_init : casadi.Function or None
        ``(x0) -> c0``: controller-internal states at ``t = 0`` (none if ``None``).
    identity_map : bool
        True when ``Phi(t, x, v) = v`` (skips the inverse map).
    """

    name: str
    rhs: ca.Function
    disturbance: ca.Function
    input_map: ca.Function
    inverse_input_map: ca.Function
    law: ca.Function
    observer_terms: ca.Function
    lumped: Optional[ca.Function]
    observer: ObserverGains
    trigger: TriggerSpec
    actuator: ActuatorSettings
    sample_time: float
    substeps: int
    divergence_bound: float
    x0: tuple
    p0: tuple = ()
    c_init: Optional[ca.Function] = None
    identity_map: bool = False

    @property
    def nx(self) -> int:
        """Number of physical states."""
        return self.rhs.size1_in(1)

    @property
    def nu(self) -> int:
        """Number of physical inputs."""
        return self.rhs.size1_in(2)

    @property
    def nd(self) -> int:
        """Number of physical disturbance inputs."""
        return self.rhs.size1_in(3)

    @property
    def np(self) -> int:
        """Number of plant parameters carried in ``p``."""
        return self.rhs.size1_in(4)

    @property
    def m(self) -> int:
        """Number of channels."""
        return self.law.size1_out(0)

    @property
    def nc(self) -> int:
        """Number of controller-internal states."""
        return self.law.size1_in(3)

    @property
    def width(self) -> int:
        """Entries of one transmitted command."""
        return self.nu if self.actuator.hold == "u" else self.m


@dataclass(frozen=True)
class StateLayout:
    """Offsets of the engine state ``z`` (see the module docstring).

    Attributes
    ----------
    sizes : tuple of int
        Length of each block, in the order of `NAMES`.
    """

    sizes: tuple

    NAMES = ("x", "xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "fifo", "c", "p", "started", "dead")

    @classmethod
    def of(cls, model: LoopModel) -> "StateLayout":
        """The layout of ``model``'s engine state.

        Parameters
        ----------
        model : LoopModel
        """
        m = model.m
        d = model.actuator.delay_samples
        return cls((model.nx, m, m, m, m, model.nu, m, d * model.width, model.nc, model.np, 1, 1))

    @property
    def size(self) -> int:
        """Total length of ``z``."""
        return int(sum(self.sizes))

    def slices(self) -> dict:
        """Block name -> `slice` into ``z``."""
        out, k = {}, 0
        for name, n in zip(self.NAMES, self.sizes):
            out[name] = slice(k, k + n)
            k += n
        return out

    def split(self, z):
        """Block name -> the part of ``z`` (SX, MX or NumPy).

        Parameters
        ----------
        z : casadi.SX or numpy.ndarray
        """
        return {name: z[s] for name, s in self.slices().items()}


def record_sizes(model: LoopModel) -> dict:
    """Rows of each field of the per-sample record.

    Parameters
    ----------
    model : LoopModel
    """
    m = model.m
    return {"x": model.nx, "u": model.nu, "u_star": m, "dhat": m, "theta": m, "event": m, "e1": m, "D": m, "fault": 1, "clipped": m}


def _any(flags) -> ca.SX:
    out = ca.SX(0)
    for k in range(flags.numel()):
        out = ca.logic_or(out, flags[k])
    return out


def build_step(model: LoopModel) -> ca.Function:
    """Build the SX sample-step Function ``step(z, j) -> (z_next, y)``.

    Parameters
    ----------
    model : LoopModel

    ``j`` is the sample index; the tick time is ``t_j = j * sample_time`` (computed,
    not accumulated, so it carries no round-off drift).
    """
    lay = StateLayout.of(model)
    z = ca.SX.sym("z", lay.size)
    j = ca.SX.sym("j")
    s = lay.split(z)
    dt = float(model.sample_time)
    t = j * dt
    m, act = model.m, model.actuator
    x, xi, dhat, theta, v_held, u_cmd = s["x"], s["xi"], s["dhat"], s["theta"], s["v_held"], s["u_cmd"]
    k_last, fifo, c, p, started, dead = s["k_last"], s["fifo"], s["c"], s["p"], s["started"], s["dead"]

    def inverse(tt, xx, uu):
        return uu if model.identity_map else model.inverse_input_map(tt, xx, uu)

    # 1-2. measure; observer output at this tick (its state was advanced last tick).
    x_n, f_n, g_n = model.observer_terms(t, x)
    # 3. ideal control.
    u_star, e1, e_n, c_dot = model.law(t, x, dhat, c)
    # 4. trigger. eps is the channel input the held command produces now, minus u*.
    v_eff = inverse(t, x, u_cmd) if act.hold == "u" else v_held
    eps = v_eff - u_star
    want = wants_event(model.trigger, eps, e_n, theta)
    if model.trigger.dwell_samples > 0:
        want = ca.logic_and(want, (j - k_last) >= model.trigger.dwell_samples)
    fire = ca.logic_or(want, started == 0)  # t = 0 always transmits
    if model.trigger.settings.scope == "vector":
        fire = ca.repmat(_any(fire), m, 1)
    any_fire = _any(fire)
    # 5. hold: refresh the transmitted channels, recompute the physical command.
    v_held_new = ca.if_else(fire, u_star, v_held)
    if act.hold == "u":
        u_cmd_new = ca.if_else(any_fire, model.input_map(t, x, v_held_new), u_cmd)
        v_eff_new = inverse(t, x, u_cmd_new)
        sent = u_cmd_new
    else:
        u_cmd_new = u_cmd
        v_eff_new = v_held_new
        sent = v_held_new
    eps_post = ca.if_else(fire, 0, v_eff_new - u_star)  # Algorithm 1, line 9: eps = 0
    # 6. delay FIFO.
    received, fifo_new = delay_fifo(fifo, sent, model.width, act.delay_samples)

    # 7. saturation, as a function of (t, x) inside the sample (hold "v" recomputes Phi).
    def applied(tt, xx):
        u = received if act.hold == "u" else model.input_map(tt, xx, received)
        return act.apply(u)

    # 8. integrate the plant over one sample: RK4 with substeps, input held.
    h = dt / model.substeps
    d_ok = ca.SX(1)
    xk = x
    for i in range(model.substeps):
        ti = t + i * h
        ks = []
        for (dtau, w) in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
            xs = xk if w is None else xk + (dtau * h) * ks[w]
            ts = ti + dtau * h
            dist = model.disturbance(ts, xs)
            d_ok = ca.logic_and(d_ok, all_finite(dist))
            ks.append(model.rhs(ts, xs, applied(ts, xs), dist, p))
        xk = xk + (h / 6.0) * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])

    u_app = applied(t, x)
    d_now = model.disturbance(t, x)
    v_app = inverse(t, x, u_app)
    # Observer: Euler step with this tick's measurement and applied input.
    xi_new, dhat_new = ftdo_euler_step(model.observer, dt, xi, dhat, x_n, v_app, f_n, g_n)
    c_new = c + dt * c_dot
    # 9. theta, with the post-reset eps.
    theta_new, clipped = theta_step(model.trigger, dt, theta, e_n, eps_post)
    k_last_new = ca.if_else(fire, j, k_last)
    lumped = model.lumped(t, x, u_app, d_now, p) if model.lumped is not None else ca.SX.zeros(m)

    # Faults, by priority: bad u*, bad disturbance, bad state, state beyond bound, bad internal state.
    over = _any(ca.fabs(xk) > model.divergence_bound)
    internal_ok = all_finite(ca.vertcat(xi_new, dhat_new, theta_new, c_new))
    fault = ca.if_else(
        all_finite(u_star) == 0, 2,
        ca.if_else(d_ok == 0, 1,
                   ca.if_else(all_finite(xk) == 0, 3,
                              ca.if_else(over, 4, ca.if_else(internal_ok == 0, 5, 0)))),
    )
    dead_new = ca.logic_or(dead, fault > 0)
    z_cand = ca.vertcat(xk, xi_new, dhat_new, theta_new, v_held_new, u_cmd_new, k_last_new, fifo_new, c_new, p, ca.SX(1), ca.SX(0))
    z_frozen = ca.vertcat(z[:-1], ca.SX(1))
    z_next = ca.if_else(dead_new, z_frozen, z_cand)
    y = ca.vertcat(x, u_app, u_star, dhat, theta, fire, e1, lumped, fault, clipped)
    # cse: common-subexpression elimination merges the repeated plant, map and
    # disturbance evaluations of the RK stages (3021 -> 2013 instructions on the
    # manipulator, about 25 % less CPU per run; identical values, no reassociation).
    return ca.Function("sample_step", [z, j], [z_next, y], ["z", "j"], ["z_next", "y"], {"cse": True})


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
    z[sl["theta"]] = model.trigger.settings.theta0 if model.trigger.kind == "dynamic" else 0.0
    z[sl["k_last"]] = -1e9
    if model.c_init is not None:
        z[sl["c"]] = np.asarray(model.c_init(x0), dtype=float).reshape(-1)
    z[sl["p"]] = np.asarray(model.p0 if p is None else p, dtype=float)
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


def cache_directory() -> Optional[Path]:
    """The private on-disk cache of compiled loops, or None if it cannot be trusted.

    ``$FTCONTROL_CACHE_DIR`` if set, else ``<tempdir>/ftcontrol-cache-<uid>``. The
    directory is created with mode 0700; it is used only if it is a real directory
    owned by this user and not accessible to group or others (a directory planted by
    someone else in a shared temp dir is refused, so no foreign library is loaded).
    """
    root = os.environ.get("FTCONTROL_CACHE_DIR") or os.path.join(tempfile.gettempdir(), f"ftcontrol-cache-{os.getuid()}")
    path = Path(root)
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        return None
    return path


def _trusted_file(path: Path) -> bool:
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


_OPT = "-O2"  # measured on the manipulator run: 17 ms vs 31 ms at -O1, ~0.7 s of gcc either way


def _compile(fn: ca.Function, compiled: bool) -> ca.Function:
    """Compile ``fn`` to C, cached by the SHA-256 of the generated C on disk and in-process.

    Uses `symbolic.compiler` (fixed gcc options, private build directory). Without a
    compiler, or with ``compiled=False``, the CasADi VM Function is returned (the
    former with a `CompilerNotice`). Without a trustworthy cache directory only the
    in-process cache of `symbolic.compiler.compile_function` is used.
    """
    if not compiled:
        return fn
    from symbolic import compiler as cc

    cache = cache_directory()
    if cc.find_compiler() is None or cache is None:
        return cc.compile_function(fn, _OPT)
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        source = cc.generate_c(fn, scratch, "fn")
        flags = " ".join((_OPT, *cc.MATH_FLAGS))  # the cache keys on every flag, not just -O
        digest = hashlib.sha256(source.read_bytes() + flags.encode() + ca.__version__.encode()).hexdigest()[:32]
        library = cache / f"loop_{digest}.so"
        if not _trusted_file(library):
            built = scratch / "fn.so"
            cc.build_shared_library(source, built, _OPT)
            staged = cache / f".loop_{digest}.{os.getpid()}.tmp"
            shutil.copyfile(built, staged)
            os.chmod(staged, 0o700)
            os.replace(staged, library)  # atomic: a half-written library is never visible
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return ca.external(fn.name(), str(library))


def _cpu_flags() -> frozenset:
    """The CPU's feature flags from ``/proc/cpuinfo`` (empty off Linux/x86-64)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


#: Vector width -> (CPU flag it needs, gcc ISA flag); the x86-64 vector-ABI variants of libmvec.
_SIMD_ISA = {4: ("avx2", "-mavx2"), 8: ("avx512f", "-mavx512f")}


def _compile_simd(step: ca.Function, model: "LoopModel", lanes: int, band: float, samples: int, math: str) -> ca.Function:
    """The SIMD summary run of `ftcontrol.simd` for ``lanes`` lanes, compiled and cached on disk.

    Raises `ftcontrol.simd.Unsupported` when the CPU, the compiler or the step cannot
    take the vector path (the caller keeps the scalar one). The ISA flag is chosen
    from the running CPU, and the cache key holds the source and every flag, so a
    library built for one CPU is never loaded on another that lacks the instructions.
    """
    from symbolic import compiler as cc

    from .simd import Unsupported, vector_summary_source

    isa = _SIMD_ISA.get(int(lanes))
    if isa is None or isa[0] not in _cpu_flags():
        raise Unsupported(f"{lanes} SIMD lanes need the CPU flag {isa[0] if isa else '(none)'}")
    cache = cache_directory()
    if cc.find_compiler() is None or cache is None:
        raise Unsupported("the SIMD path needs gcc and a trusted cache directory")
    one = build_lockstep(step, model, 1, band)
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        scalar = cc.generate_c(one, scratch, "lane").read_text()
        code = vector_summary_source(scalar, lanes, step.size1_in(0), model.m + 3, samples, math=math)
        flags = [_OPT, isa[1], *cc.MATH_FLAGS]
        digest = hashlib.sha256(code.encode() + " ".join(flags).encode() + ca.__version__.encode()).hexdigest()[:32]
        library = cache / f"simd_{digest}.so"
        if not _trusted_file(library):
            source = scratch / "simd.c"
            source.write_text(code)
            built = scratch / "simd.so"
            cmd = [cc.find_compiler(), "-shared", "-fPIC", *flags, "-o", str(built), str(source), "-lmvec", "-lm"]
            import subprocess

            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            if proc.returncode != 0:
                raise Unsupported(f"the SIMD build failed: {proc.stderr.strip()[:500]}")
            staged = cache / f".simd_{digest}.{os.getpid()}.tmp"
            shutil.copyfile(built, staged)
            os.chmod(staged, 0o700)
            os.replace(staged, library)  # atomic, as in _compile
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return ca.external("summary_run", str(library))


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
    run_function: ca.Function = field(init=False)
    _summary: dict = field(init=False, default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise ValueError("an engine needs at least one sample")
        self.layout = StateLayout.of(self.model)
        self.step = build_step(self.model)
        run = build_run(self.step, self.samples, self.layout.size)
        self.run_function = _compile(run, self.compiled)

    def summary_function(self, lanes: int, band: float, groups: int = 1, threads: int = 1,
                         vector_math: Optional[str] = None) -> ca.Function:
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
            by CSE). Otherwise the SIMD rewrite of `ftcontrol.simd` (one vector
            instruction per ``lanes`` = 4 (AVX2) or 8 (AVX-512) runs): ``"exact"``
            keeps scalar libm per lane (bit-identical to None), ``"libmvec"`` uses
            glibc's vector sin/cos/pow (within 4 ulp per call, about 3x faster on
            the manipulator; event-triggered runs then differ from `run` wherever
            an ulp tips a trigger decision). Falls back to None, with a
            `RuntimeWarning`, where the CPU or compiler cannot take it.

        The compiled group function is cached per ``(lanes, band, vector_math)`` (and
        its C on disk by content hash); the maps around it cost nothing to build.
        """
        if vector_math not in (None, "exact", "libmvec"):
            raise ValueError(f"vector_math must be None, 'exact' or 'libmvec', not {vector_math!r}")
        key = (int(lanes), float(band)) + ((vector_math,) if vector_math else ())
        base = self._summary.get(key)
        if base is None and vector_math and self.compiled:
            from .simd import Unsupported

            try:
                base = self._summary[key] = _compile_simd(self.step, self.model, int(lanes), float(band), self.samples, vector_math)
            except Unsupported as exc:
                import warnings

                warnings.warn(f"SIMD lanes unavailable ({exc}); using scalar compiled lanes", RuntimeWarning, stacklevel=2)
        if base is None:
            run = build_summary_run(build_lockstep(self.step, self.model, int(lanes), float(band)), self.samples)
            base = self._summary[key] = _compile(run, self.compiled)
        if groups == 1:
            return base
        mkey = key + (int(groups), int(threads))
        mapped = self._summary.get(mkey)
        if mapped is None:
            mapped = base.map(int(groups), "thread", int(threads)) if threads > 1 else base.map(int(groups))
            if len(self._summary) > 64:  # chunk sizes vary at most at the tail; keep the cache small anyway
                self._summary = {k: v for k, v in self._summary.items() if len(k) <= 3}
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
        copies); both arrays are locals that outlive the single ``evaluate`` call.
        The last group is padded with copies of the last run, whose rows are dropped.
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
        fn = self.summary_function(L, band, G, max(1, min(int(threads), G)), vector_math)
        k = self.model.m + 3
        out = np.empty((G, self.samples, L, k))
        buf, evaluate = fn.buffer()
        buf.set_arg(0, memoryview(Z0))
        buf.set_res(0, memoryview(out))
        evaluate()
        del buf, evaluate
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

    def run(self, x0: Optional[Sequence[float]] = None, p: Optional[Sequence[float]] = None) -> dict:
        """Simulate once.

        Parameters
        ----------
        x0 : sequence of float, optional
            Physical initial state (default ``model.x0``).
        p : sequence of float, optional
            True plant parameters (default ``model.p0``).

        Returns
        -------
        dict
            The per-sample record, arrays shaped ``(rows, N)`` (see `RECORD`).
        """
        z0 = np.ascontiguousarray(initial_state(self.model, x0, p), dtype=float)
        # CasADi's buffer interface writes the result straight into a NumPy array
        # (column-major (ny, N) = row-major (N, ny)); converting the returned DM would
        # cost about half as much again as the simulation itself.
        buf, evaluate = self.run_function.buffer()
        out = np.empty((self.samples, self.run_function.size1_out(0)))
        buf.set_arg(0, memoryview(z0))
        buf.set_res(0, memoryview(out))
        evaluate()
        return self._unpack(out.T)

    def run_batch(self, x0s: np.ndarray, ps: Optional[np.ndarray] = None) -> list:
        """Simulate a batch of initial states and parameters with CasADi ``map``.

        Parameters
        ----------
        x0s : array_like, shape (B, nx)
            One initial state per row.
        ps : array_like, shape (B, np), optional
            One parameter vector per row (default ``model.p0`` for all).

        Returns
        -------
        list of dict
            One record per row, as `run` returns.
        """
        x0s = np.atleast_2d(np.asarray(x0s, dtype=float))
        B = x0s.shape[0]
        if ps is None:
            ps = np.tile(np.asarray(self.model.p0, dtype=float), (B, 1))
        Z0 = np.column_stack([initial_state(self.model, x0s[b], ps[b]) for b in range(B)])
        batched = self.run_function.map(B)
        Y = np.asarray(batched(Z0))
        N = self.samples
        return [self._unpack(Y[:, b * N : (b + 1) * N]) for b in range(B)]


#: Per-tick, per-run signals of the summary path (`build_summary_run`), in order.
SUMMARY_SIGNALS = ("outside", "e1", "event", "fault")


def build_lockstep(step: ca.Function, model: LoopModel, lanes: int, band: float) -> ca.Function:
    """``wide(Z, j) -> (Z_next, S)``: ``lanes`` runs advanced in lock-step by one tick.

    Parameters
    ----------
    step : casadi.Function
        The sample step of `build_step`.
    model : LoopModel
    lanes : int
        Runs per lock-step group (columns of ``Z``).
    band : float
        Settling band: ``outside = any_i |e1_i| >= band`` (as `ftcontrol.metrics.settling_time`).

    Notes
    -----
    All lanes share the tick index ``j``, so after common-subexpression elimination
    every signal that depends on time only (references and their derivatives,
    time-only disturbances) is evaluated once per tick for the whole group. ``S``
    keeps only what a run summary needs, per lane: ``outside, e1 (m), event (any
    channel), fault`` (`SUMMARY_SIGNALS`), instead of the full record.
    """
    nz = step.size1_in(0)
    sizes = record_sizes(model)
    offs, k = {}, 0
    for name, n in sizes.items():
        offs[name] = slice(k, k + n)
        k += n
    Z = ca.SX.sym("Z", nz, lanes)
    j = ca.SX.sym("j")
    z_next, s_cols = [], []
    for b in range(lanes):
        zn, y = step(Z[:, b], j)
        e1 = y[offs["e1"]]
        z_next.append(zn)
        s_cols.append(ca.vertcat(_any(ca.fabs(e1) >= band), e1, _any(y[offs["event"]] > 0.5), y[offs["fault"]]))
    return ca.Function("lockstep", [Z, j], [ca.horzcat(*z_next), ca.horzcat(*s_cols)], ["Z", "j"], ["Z_next", "S"], {"cse": True})


def build_summary_run(wide: ca.Function, samples: int) -> ca.Function:
    """``run(Z0) -> S``: ``samples`` lock-step ticks by ``mapaccum``.

    Parameters
    ----------
    wide : casadi.Function
        From `build_lockstep`.
    samples : int
        Ticks ``N``.

    ``S`` is ``(k, lanes * N)``: column-major, so a NumPy result buffer of shape
    ``(N, lanes, k)`` (row-major) receives it without any copy.
    """
    acc = wide.mapaccum("all_samples", samples)
    Z0 = ca.MX.sym("Z0", wide.size1_in(0), wide.size2_in(0))
    _, S = acc(Z0, ca.DM(np.arange(samples, dtype=float)).T)
    return ca.Function("summary_run", [Z0], [S], ["Z0"], ["S"])


def summarise(S: np.ndarray, sample_time: float, metrics_from: float, m: int) -> dict:
    """Per-run summary of lock-step output, vectorised over runs.

    Parameters
    ----------
    S : ndarray, shape (N, B, m + 3)
        Per tick and run: ``outside, e1 (m), event, fault`` (`SUMMARY_SIGNALS`).
    sample_time : float
    metrics_from : float
        Start of the RMS window (ticks with ``t >= metrics_from``).
    m : int
        Channels.

    Returns
    -------
    dict
        Arrays over runs ``B``: ``fault_index`` (first faulty tick, -1 if none),
        ``fault_code``, ``settle_index`` (first tick after the last one outside
        the band, -1 if the last tick is outside: never settled), ``events`` (ticks
        with a transmission, up to the fault), ``sum_sq_after`` (``(B, m)``, sum
        of ``e1**2`` over the RMS window), ``ticks_after``.
    """
    N, B, _ = S.shape
    fault = S[:, :, m + 2]
    faulty = fault != 0
    any_fault = faulty.any(axis=0)
    fault_index = np.where(any_fault, faulty.argmax(axis=0), -1)
    fault_code = np.where(any_fault, fault[np.maximum(fault_index, 0), np.arange(B)], 0).astype(np.int64)
    outside = S[:, :, 0] > 0.5
    last_out = N - 1 - outside[::-1].argmax(axis=0)
    settle_index = np.where(outside.any(axis=0), last_out + 1, 0)
    settle_index = np.where(outside[-1], -1, settle_index)
    ticks = np.arange(N)
    live = ticks[:, None] < np.where(any_fault, fault_index, N)[None, :]
    events = np.count_nonzero((S[:, :, m + 1] > 0.5) & live, axis=0)
    first = int(np.searchsorted(ticks * sample_time, metrics_from - 1e-12))
    e1 = S[first:, :, 1 : m + 1]
    return {"fault_index": fault_index.astype(np.int64), "fault_code": fault_code, "settle_index": settle_index.astype(np.int64),
            "events": events.astype(np.int64), "sum_sq_after": np.einsum("nbm,nbm->bm", e1, e1), "ticks_after": N - first}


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


__all__ = ["FAULTS", "RECORD", "SUMMARY_SIGNALS", "build_lockstep", "build_summary_run", "summarise", "cache_directory", "LoopModel", "StateLayout", "build_step", "build_run", "initial_state", "Engine", "first_fault", "record_sizes"]
