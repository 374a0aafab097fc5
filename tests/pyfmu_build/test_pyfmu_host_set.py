"""Slave.set_by_host(): which variables the host set before the end of initialisation, whatever the value."""

from __future__ import annotations

import pytest
from pyfmu_test_support import SLAVE_FILES, open_slave

from pyfmu_build.builder import load_slave_class


def _report(slave) -> tuple:
    names = slave.getString([slave.vr["set_names"]])[0].decode()
    return tuple(names.split(",")) if names else (), slave.getInteger([slave.vr["set_count"]])[0]


def _initialise(slave):
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def test_a_variable_set_to_its_start_value_counts_as_set_and_one_left_alone_does_not(unzipped):
    slave = open_slave(unzipped["HostSet"])
    try:
        # every one of these is its start value
        slave.setReal([slave.vr["a"]], [1.0])
        slave.setInteger([slave.vr["n"]], [3])
        slave.setBoolean([slave.vr["on"]], [True])
        slave.setString([slave.vr["label"]], ["start"])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        # in initialisation mode too (an input), and twice (recorded once)
        slave.setReal([slave.vr["u1"], slave.vr["u1"]], [1.0, 1.0])
        slave.exitInitializationMode()
        assert _report(slave) == (("a", "label", "n", "on", "u1"), 5)
        # while stepping a host changes inputs and tunable parameters, which does not enter the record
        slave.setReal([slave.vr["k"], slave.vr["u0"]], [2.0, 4.0])
        slave.doStep(0.0, 0.1)
        assert _report(slave) == (("a", "label", "n", "on", "u1"), 5)
        assert slave.getReal([slave.vr[name] for name in ("y0", "y1", "y2")]) == [8.0, 2.0, 4.0]
    finally:
        slave.terminate()
        slave.freeInstance()


def test_nothing_set_means_an_empty_record(unzipped):
    slave = open_slave(unzipped["HostSet"])
    try:
        _initialise(slave)
        assert _report(slave) == ((), 0)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_the_record_is_complete_when_initial_outputs_are_read_in_initialisation_mode(unzipped):
    slave = open_slave(unzipped["HostSet"])
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        assert _report(slave) == ((), 0)
        slave.setReal([slave.vr["b"]], [2.0])
        assert _report(slave) == (("b",), 1)  # setup() reran after the set, with b recorded
        slave.exitInitializationMode()
    finally:
        slave.terminate()
        slave.freeInstance()


def test_fmi2_reset_clears_the_record(unzipped):
    slave = open_slave(unzipped["HostSet"])
    try:
        slave.setReal([slave.vr["a"]], [1.0])
        _initialise(slave)
        assert _report(slave) == (("a",), 1)
        slave.terminate()
        slave.reset()
        # set after the reset only: the earlier record is gone with the old slave object
        slave.setString([slave.vr["label"]], ["start"])
        _initialise(slave)
        assert _report(slave) == (("label",), 1)
        slave.terminate()
        slave.reset()
        slave.setReal([slave.vr["a"]], [5.0])
        slave.reset()  # a set that was never passed to the slave is forgotten too
        _initialise(slave)
        assert _report(slave) == ((), 0)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_the_fmu_state_holds_the_record(unzipped):
    slave = open_slave(unzipped["HostSet"])
    try:
        slave.setReal([slave.vr["a"]], [1.0])
        state = slave.getFMUstate()  # in Instantiated, with a recorded
        slave.reset()
        slave.setReal([slave.vr["b"]], [2.0])
        slave.setFMUstate(state)
        _initialise(slave)
        assert _report(slave) == (("a",), 1)
        slave.freeFMUstate(state)
    finally:
        slave.terminate()
        slave.freeInstance()


def test_outside_an_fmu_apply_host_values_sets_and_records():
    slave = load_slave_class(SLAVE_FILES["HostSet"])()
    assert slave.set_by_host() == frozenset()
    slave.apply_host_values(a=1, n=3, label="start", u2=2)
    assert slave.set_by_host() == {"a", "n", "label", "u2"}
    assert type(slave.a) is float and slave.a == 1.0
    slave.b = 7.0  # an assignment is no host's set
    assert "b" not in slave.set_by_host()
    with pytest.raises(ValueError, match="HostSet has no variable 'c'"):
        slave.apply_host_values(c=1.0)
    with pytest.raises(ValueError, match="HostSet.y0 .*cannot be set by the host"):
        slave.apply_host_values(y0=1.0)
    with pytest.raises(ValueError, match="String variable 'label' takes a str"):
        slave.apply_host_values(label=3)
