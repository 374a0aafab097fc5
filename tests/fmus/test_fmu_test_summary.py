"""The one-line summaries of `quav-ftc fmu-test`, and the FMUs' variable descriptions as a host shows them."""

import re
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from quav_ftc.cosim.regression import Trace, compare


def _trace(**columns):
    return Trace(path=Path("reference.csv"), time=np.array([0.0, 0.1, 0.2]),
                 columns={name: np.asarray(values, dtype=float) for name, values in columns.items()})


def test_an_exact_match_says_so_instead_of_naming_a_worst_sample():
    reference = _trace(X=[0.0, 1.0, 2.0], Y=[3.0, 4.0, 5.0])
    comparison = compare(np.column_stack(list(reference.columns.values())), reference, 1e-9, 1e-12)
    assert comparison.passed
    assert comparison.summary() == ("2 outputs x 3 samples match (rtol=1e-09, atol=1e-12); "
                                    "all 2 channels match exactly")


def test_a_match_within_tolerance_names_the_worst_sample_with_its_numbers():
    reference = _trace(X=[0.0, 1.0, 2.0], Y=[3.0, 4.0, 5.0])
    outputs = np.column_stack(list(reference.columns.values()))
    outputs[2, 1] += 4e-9
    summary = compare(outputs, reference, 1e-9, 1e-12).summary()
    assert summary.startswith("2 outputs x 3 samples match (rtol=1e-09, atol=1e-12); worst Y at t=0.2: ")
    assert "reference 5.0, error 4e-09" in summary


def test_no_description_repeats_a_phrase(quadrotor_fmus):
    repeated = re.compile(r"(\b\w[\w ]{5,}\w\b) \1\b")
    for name, fmu in quadrotor_fmus.items():
        for variable in read_model_description(str(fmu)).modelVariables:
            assert variable.description, (name, variable.name)
            assert not repeated.search(variable.description), (name, variable.name, variable.description)


def test_every_output_declares_no_direct_feedthrough(quadrotor_fmus):
    # Plant states and scenario values at a communication point do not depend on inputs set there,
    # and the controller is sampled: a generic master may step them in any order without an
    # algebraic loop. (The Plant's measured_* and motor_* list the states, Model Exchange's Knowns: outputs, no
    # input.)
    for name, fmu in quadrotor_fmus.items():
        model = read_model_description(str(fmu))
        outputs = model.outputs
        states = {unknown.variable.name for unknown in outputs if unknown.dependencies == []}
        assert outputs and all({v.name for v in unknown.dependencies} <= states and
                               all(v.causality == "output" for v in unknown.dependencies) for unknown in outputs), name
