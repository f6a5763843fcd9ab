"""The closed loop reproduces its golden trajectories to 1e-12 (golden_cases.py says which)."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import golden_cases  # noqa: E402  (beside this test)

pytestmark = pytest.mark.slow
TOLERANCE = 1e-12


@pytest.fixture(scope='module')
def golden():
    with np.load(golden_cases.GOLDEN) as stored:
        return {name: stored[name] for name in stored.files}


@pytest.fixture(scope='module')
def computed():
    return golden_cases.all_cases()


def test_every_case_reproduces_its_golden_trajectory(golden, computed):
    assert set(computed) == set(golden), 'golden_cases.py --write after adding or removing a case'
    for name, value in computed.items():
        np.testing.assert_allclose(value, golden[name], rtol=0.0, atol=TOLERANCE, err_msg=name)


def test_the_cases_exercise_what_they_are_named_for(golden):
    # The saturating start holds the integral; the diverging rates trip the guard; without
    # adaptation the gains never move; the noisy runs differ from the clean ones.
    assert golden['diverging.resets'] > 0
    assert golden['mismatched_clean.resets'] == 0
    fixed = golden['fixed.gains']
    assert np.all(fixed == fixed[0])
    assert not np.allclose(golden['nominal_noisy.errors'], golden['nominal_clean.errors'])
    assert golden['saturating.errors'][0] > 3.0
    for law in ('paper', 'scheduled'):
        np.testing.assert_allclose(golden[f'population.{law}.compiled'],
                                   golden[f'population.{law}.cores'], rtol=1e-9)
