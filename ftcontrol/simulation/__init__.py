"""The sampled-data simulation: one sample as two CasADi Functions, composed and compiled.

Modules, one job each:

- `ftcontrol.simulation.api`: `simulate`, overrides, settings checks, `build_loop`, `engine_for`;
- `ftcontrol.simulation.model`: `LoopModel`, the loop as CasADi Functions and numbers;
- `ftcontrol.simulation.layout`: the engine state, the per-sample record, fault codes;
- `ftcontrol.simulation.tick`: the controller tick, the plant step, their composition;
- `ftcontrol.simulation.functions`: the public `controller_tick` and `plant_step`;
- `ftcontrol.simulation.integrators`: the registry of plant integrators;
- `ftcontrol.simulation.actuator`: hold, delay FIFO, saturation;
- `ftcontrol.simulation.runner`: `Engine`, the compiled run;
- `ftcontrol.simulation.segments`: long runs in segments, bounded memory, `record=` thinning;
- `ftcontrol.simulation.lockstep`, `ftcontrol.simulation.simd`: summary lanes;
- `ftcontrol.simulation.cache`: the one content-hashed cache of compiled loops;
- `ftcontrol.simulation.result`: `SimulationResult`;
- `ftcontrol.simulation.metrics`: the performance metrics of a run, as functions of arrays;
- `ftcontrol.simulation.summaries`: the per-tick sums of batch lanes and streamed runs, and their metrics;
- `ftcontrol.simulation.plots`: the figure of a run and the rules every figure keeps;
- `ftcontrol.simulation.reference_stepper`: the NumPy twin of the tick, for tests;
- `ftcontrol.simulation.interop`: python-control systems.
"""
from __future__ import annotations

from .api import (apply_overrides, build_loop, engine_for, make_result, parameter_symbols, problem_hash, simulate,
                  validate_simulation)
from .functions import controller_tick, plant_step
from .model import LoopModel
from .runner import Engine

__all__ = ["simulate", "apply_overrides", "validate_simulation", "build_loop", "engine_for", "make_result", "problem_hash",
           "parameter_symbols", "controller_tick", "plant_step", "LoopModel", "Engine"]
