"""The controllers' tests' fixture (tests/support/paper_problem.npz) is what the design pass builds today.

The tests of ``controllers`` read the paper scenario's design problem from that
file and import no ``twin``; here it is checked against
:func:`twin.design.problem.design_problem`, array by array and bit for bit, and a
design made by ``controllers`` alone from it equals :func:`twin.design.designs.design_one`'s.
After a change of the plant, the scenario or the design pass, rewrite it:
``cd tests && python -m support.paper_problem``.
"""

from __future__ import annotations

import numpy as np
import pytest

from support import paper_problem
from twin.design.designs import design_one
from twin.scenario import Scenario


def test_the_fixture_is_the_design_pass_bit_for_bit():
    stored = paper_problem._data()
    built = paper_problem.arrays()
    assert sorted(stored) == sorted(built)
    for key, value in built.items():
        assert stored[key].shape == value.shape, key
        assert np.array_equal(stored[key], value), key
    assert stored["friction/vertices/A"].shape == (4, 6, 6) and stored["rigid/vertices/A"].shape == (4, 4, 4)


@pytest.mark.parametrize("name", ["hinf", "robust_lq"])
def test_a_design_from_the_fixture_is_the_design_pass_s(name):
    alone, bridged = paper_problem.paper_design(name), design_one(Scenario(), name)
    np.testing.assert_array_equal(alone.K, bridged.K)
    assert alone.bound == bridged.bound and alone.certificate.ok == bridged.certificate.ok
    assert [c.spectral_radius for c in alone.loop_certificate.checks] == \
        [c.spectral_radius for c in bridged.loop_certificate.checks]
