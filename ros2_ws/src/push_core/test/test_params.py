"""Declaring dataclass parameters on a node and applying changed values."""

from dataclasses import dataclass

import numpy as np
from push_core.params import declare_from_defaults, replace_known
import pytest


@dataclass(frozen=True)
class Params:
    name: str = 'bin'
    size: tuple = (0.4, 0.3, 0.1)
    seed: int = 0


class FakeNode:
    """Records declarations; overrides play the part of --ros-args values."""

    def __init__(self, overrides):
        self.declared, self.overrides = {}, overrides

    def declare_parameter(self, name, value):
        self.declared[name] = value

    def get_parameter(self, name):
        class Value:
            value = self.overrides.get(name, self.declared[name])
        return Value


def test_declares_tuples_as_lists_and_returns_current_values():
    node = FakeNode({'seed': 7})
    values = declare_from_defaults(node, Params(), ('name', 'size', 'seed'))
    assert node.declared == {'name': 'bin', 'size': [0.4, 0.3, 0.1], 'seed': 0}
    assert values == {'name': 'bin', 'size': [0.4, 0.3, 0.1], 'seed': 7}


def test_replace_known_makes_arrays_tuples_and_ignores_other_keys():
    new = replace_known(Params(), {'size': np.array([1.0, 2.0, 3.0]), 'seed': 3,
                                   'other': 1}, ('name', 'size', 'seed'))
    assert new == Params('bin', (1.0, 2.0, 3.0), 3)
    assert replace_known(Params(), {'size': [1, 2, 3]}, ('size',)).size == (1, 2, 3)
    assert replace_known(Params(), {'seed': 5}, ('size',)) == Params()


def test_replace_known_keeps_dataclass_errors():
    with pytest.raises(TypeError):
        replace_known(Params(), {'missing': 1}, ('missing',))


def test_check_ranges():
    from push_core.params import check_ranges
    ranges = {'size': (0.01, 1.0), 'seed': (0, 10)}
    check_ranges(Params(), ranges)
    with pytest.raises(ValueError, match=r'expected size a number in \[0.01, 1\], got '
                                         r'\(0.4, 3.0, 0.1\)'):
        check_ranges(Params(size=(0.4, 3.0, 0.1)), ranges)
    with pytest.raises(ValueError, match=r'expected seed an integer in \[0, 10\], got 11'):
        check_ranges(Params(seed=11), ranges)
    with pytest.raises(ValueError, match=r'got \(nan, 0.3'):
        check_ranges(Params(size=(float('nan'), 0.3, 0.1)), ranges)
    with pytest.raises(ValueError, match='got True'):
        check_ranges(Params(seed=True), ranges)
