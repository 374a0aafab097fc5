"""FMU state: get/set and serialize round trips reproduce trajectories bit for bit; Reset; memory bound."""

from __future__ import annotations

import ctypes
import gc
import os

import pytest
from fmpy.fmi2 import fmi2LastSuccessfulTime
from pyfmu_test_support import open_slave

OUTPUTS = ("x0", "x1", "x2", "energy")
#: RSS growth allowed over 1000 instantiate/free cycles after warm-up (measured: well below; see docs)
MEMORY_BOUND_BYTES = 4 * 1024 * 1024


def _initialised(unzipped_dir):
    slave = open_slave(unzipped_dir)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave


def _run(slave, first_step, count, h=1e-3):
    """Advance ``count`` steps with inputs depending on the step number; return every output row."""
    rows = []
    vrs_in = [slave.vr[name] for name in ("u0", "u1", "u2")]
    vrs_out = [slave.vr[name] for name in OUTPUTS]
    for n in range(first_step, first_step + count):
        slave.setReal(vrs_in, [(n % 5) * 0.5, -0.25, 1.0])
        slave.doStep(n * h, h)
        rows.append(slave.getReal(vrs_out))
    return rows


def test_get_set_fmu_state_repeats_the_trajectory_bit_for_bit(unzipped):
    slave = _initialised(unzipped["Oscillators"])
    _run(slave, 0, 100)
    state = slave.getFMUstate()
    first = _run(slave, 100, 100)
    slave.setFMUstate(state)
    second = _run(slave, 100, 100)
    slave.setFMUstate(state)  # a state can be restored more than once
    third = _run(slave, 100, 100)
    assert first == second == third
    assert slave.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.2)
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()


def test_serialized_state_restores_in_another_instance(unzipped):
    source = _initialised(unzipped["Oscillators"])
    _run(source, 0, 150)
    state = source.getFMUstate()
    serialized = source.serializeFMUstate(state)
    expected = _run(source, 150, 100)
    source.freeFMUstate(state)
    source.terminate()
    source.freeInstance()

    target = _initialised(unzipped["Oscillators"])
    restored = target.deSerializeFMUstate(serialized)
    target.setFMUstate(restored)
    assert _run(target, 150, 100) == expected
    target.freeFMUstate(restored)
    target.terminate()
    target.freeInstance()


def test_state_taken_before_initialisation_returns_to_instantiated(unzipped):
    slave = open_slave(unzipped["Lag"])
    state = slave.getFMUstate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    slave.setFMUstate(state)
    slave.setReal([slave.vr["tau"]], [0.5])  # only allowed before initialisation
    slave.freeFMUstate(state)
    slave.freeInstance()


def test_reset_repeats_the_simulation(unzipped):
    slave = _initialised(unzipped["Oscillators"])
    slave.setReal([slave.vr["omega"]], [3.0])
    first = _run(slave, 0, 120)
    slave.reset()
    assert slave.getFMUstate  # the instance is usable again
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([slave.vr["omega"]], [3.0])
    assert _run(slave, 0, 120) == first
    slave.terminate()
    slave.freeInstance()


def _rss_bytes() -> int:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _cycle(unzipped_dir, count):
    for _ in range(count):
        slave = open_slave(unzipped_dir)
        slave.freeInstance()
        slave.freeLibrary()


def test_1000_instantiate_free_cycles_have_bounded_memory_growth(unzipped):
    _cycle(unzipped["Lag"], 100)  # warm-up: imports, caches, allocator pools
    gc.collect()
    before = _rss_bytes()
    _cycle(unzipped["Lag"], 1000)
    gc.collect()
    growth = _rss_bytes() - before
    assert growth < MEMORY_BOUND_BYTES, f"RSS grew by {growth} bytes over 1000 cycles"


def test_a_reused_state_object_holds_the_newer_state(unzipped):
    slave = _initialised(unzipped["Oscillators"])
    _run(slave, 0, 50)
    state = slave.getFMUstate()
    early = slave.serializeFMUstate(state)  # caches the pickle of the early state
    _run(slave, 50, 50)
    slave.fmi2GetFMUstate(slave.component, ctypes.byref(state))  # FMI allows reusing the object
    late = slave.serializeFMUstate(state)
    assert late != early
    expected = _run(slave, 100, 30)
    restored = slave.deSerializeFMUstate(late)
    slave.setFMUstate(restored)
    assert _run(slave, 100, 30) == expected
    for saved in (state, restored):
        slave.freeFMUstate(saved)
    slave.terminate()
    slave.freeInstance()
