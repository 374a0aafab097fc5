"""RealBlock and VariableGroup: variables declared together under one class attribute, expanded by the Slave class."""

from __future__ import annotations

import pytest

from pyfmu_build import Integer, Real, RealBlock, Slave, String, VariableGroup
from pyfmu_build.builder import model_description


def _names(slave_class) -> list:
    return [(variable.name, reference) for variable, reference in slave_class.variables()]


class Blocks(Slave):
    first = Real(causality="output")
    inputs = RealBlock(["a", "b", "c"], "input", units=["m", "s", "1"], descriptions=lambda name: f"in {name}",
                       starts=lambda name: {"a": 1.0, "b": 2.0, "c": 3.0}[name])
    choices = VariableGroup({"mode": String("x", causality="parameter"), "count": Integer(2, causality="parameter"),
                             "gain": Real(0.5, causality="parameter")})
    last = Real(causality="output")
    outputs = RealBlock(["p", "q"], "output", units="m", descriptions="doubled")

    def step(self, time, step_size):
        Blocks.outputs.write(self, [2.0 * value for value in Blocks.inputs.read(self)[:2]])


def test_group_variables_take_the_groups_place_in_order_within_their_type():
    assert _names(Blocks) == [("first", 0), ("a", 1), ("b", 2), ("c", 3), ("gain", 4), ("last", 5), ("p", 6),
                              ("q", 7), ("count", 8), ("mode", 9)]
    assert [Blocks.a.unit, Blocks.b.unit, Blocks.c.unit, Blocks.p.unit] == ["m", "s", "1", "m"]
    assert Blocks.a.description == "in a" and Blocks.q.description == "doubled"
    assert [Blocks.a.start, Blocks.b.start, Blocks.c.start] == [1.0, 2.0, 3.0]
    assert Blocks.a.causality == "input" and Blocks.p.causality == "output" and Blocks.p.start is None
    assert Blocks.inputs.names == ("a", "b", "c") and len(Blocks.inputs) == 3
    assert 'name="p" valueReference="6"' in model_description(Blocks, "Blocks", "{guid}")


def test_a_block_reads_and_writes_the_instance_attributes():
    slave = Blocks()
    assert Blocks.inputs.read(slave) == (1.0, 2.0, 3.0)
    slave.b = 5.0
    slave.step(0.0, 0.1)
    assert (slave.p, slave.q) == (2.0, 10.0)
    with pytest.raises(ValueError):
        Blocks.outputs.write(slave, [1.0])  # another length is refused, not truncated
    one = RealBlock(["z"], "output")
    assert one.read(type("Z", (), {"__init__": lambda self: setattr(self, "z", 4.0)})()) == (4.0,)
    assert Blocks.inputs.first_non_finite([1.0, float("inf"), float("nan")]) == "b"
    assert Blocks.inputs.first_non_finite([1.0, 2.0, 3.0]) is None


def test_a_subclass_inherits_the_groups():
    class Derived(Blocks):
        extra = Real(causality="output")

    assert [name for name, _ in _names(Derived)] == ["first", "a", "b", "c", "gain", "last", "p", "q", "extra",
                                                    "count", "mode"]
    derived = Derived()
    derived.step(0.0, 0.1)
    assert (derived.p, derived.q) == (2.0, 4.0)


@pytest.mark.parametrize("body, message", [
    ("x = Real(causality='output')\n    block = RealBlock(['x', 'y'], 'output')",
     "variable 'x' of the RealBlock is defined already"),
    ("one = RealBlock(['x'], 'output')\n    two = RealBlock(['x'], 'output')",
     "variable 'x' of the RealBlock is defined"),
    ("step = 1\n    group = VariableGroup({'step': Real(causality='output')})", "variable 'step' of the VariableGroup"),
    ("block = RealBlock(['x'], 'input', starts=[float('nan')])", r"Real 'x'\): start must be finite"),
])
def test_clashing_or_invalid_group_declarations_are_refused_when_the_class_is_defined(body, message):
    with pytest.raises(ValueError, match=message):
        exec(f"class Bad(Slave):\n    {body}\n", {"Slave": Slave, "Real": Real, "RealBlock": RealBlock,
                                                 "VariableGroup": VariableGroup})


@pytest.mark.parametrize("make, message", [
    (lambda: RealBlock([], "input"), "at least one name"),
    (lambda: RealBlock(["a", "a"], "input"), "'a' is named twice"),
    (lambda: RealBlock(["a-b"], "input"), "'a-b' is not an attribute name"),
    (lambda: RealBlock(["a", "b"], "input", units=["m"]), "1 units for 2 variables"),
    (lambda: VariableGroup({"a": 1.0}), "'a' must be a Real, Integer, Enumeration, Boolean or String declaration"),
])
def test_bad_groups_are_refused(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_first_non_finite_is_none_when_finite_values_overflow_their_sum():
    from pyfmu_build import RealBlock

    block = RealBlock(["a", "b", "c"], "input")
    assert block.first_non_finite([1e308, 1e308, 0.0]) is None
    assert block.first_non_finite([1e308, 1e308, float("nan")]) == "c"
    assert block.first_non_finite([0.0, float("-inf"), 1.0]) == "b"
