"""GAE against hand calculations (gamma = 0.9, lambda = 0.8, one environment, three steps)."""
import numpy as np
import pytest

from spacetime.ppo import compute_gae, successor_values

GAMMA, LAM = 0.9, 0.8
REWARDS = np.array([[1.0], [1.0], [1.0]])
VALUES = np.array([[0.5], [0.4], [0.3]])
LAST_VALUE = np.array([0.2])
NO = np.zeros((3, 1), dtype=bool)


def _flags(step):
    flags = NO.copy()
    flags[step, 0] = True
    return flags


def test_no_episode_end():
    # delta_2 = 1 + .9*.2 - .3 = .88; delta_1 = 1 + .9*.3 - .4 = .87; delta_0 = 1 + .9*.4 - .5 = .86
    # A_2 = .88; A_1 = .87 + .72*.88 = 1.5036; A_0 = .86 + .72*1.5036 = 1.942592
    next_values = successor_values(VALUES, LAST_VALUE, np.zeros_like(VALUES), NO)
    np.testing.assert_allclose(next_values[:, 0], [0.4, 0.3, 0.2])
    adv, ret = compute_gae(REWARDS, VALUES, next_values, NO, NO, GAMMA, LAM)
    np.testing.assert_allclose(adv[:, 0], [1.942592, 1.5036, 0.88])
    np.testing.assert_allclose(ret[:, 0], [2.442592, 1.9036, 1.18])


def test_termination_cuts_the_sum_and_the_bootstrap():
    # step 1 ends in a terminal state: delta_1 = 1 - .4 = .6 and A_1 does not see step 2
    # A_2 = .88; A_1 = .6; A_0 = .86 + .72*.6 = 1.292
    terminated = _flags(1)
    final = np.zeros_like(VALUES)
    final[1, 0] = 9.0  # whatever a terminal observation's value is, it must not count
    next_values = successor_values(VALUES, LAST_VALUE, final, terminated)
    adv, _ = compute_gae(REWARDS, VALUES, next_values, terminated, terminated, GAMMA, LAM)
    np.testing.assert_allclose(adv[:, 0], [1.292, 0.6, 0.88])


def test_truncation_bootstraps_from_the_final_observation():
    # step 1 hits a time limit; V(final observation) = 2:
    # delta_1 = 1 + .9*2 - .4 = 2.4; A_1 = 2.4; A_0 = .86 + .72*2.4 = 2.588; A_2 = .88
    truncated = _flags(1)
    final = np.zeros_like(VALUES)
    final[1, 0] = 2.0
    next_values = successor_values(VALUES, LAST_VALUE, final, truncated)
    adv, _ = compute_gae(REWARDS, VALUES, next_values, NO, truncated, GAMMA, LAM)
    np.testing.assert_allclose(adv[:, 0], [2.588, 2.4, 0.88])


def test_lambda_limits():
    rng = np.random.default_rng(0)
    rewards = rng.random((6, 2))
    values = rng.random((6, 2))
    next_values = rng.random((6, 2))
    no = np.zeros((6, 2), dtype=bool)
    adv0, _ = compute_gae(rewards, values, next_values, no, no, GAMMA, 0.0)
    np.testing.assert_allclose(adv0, rewards + GAMMA * next_values - values)
    # lambda = 1 with a consistent value chain: returns are discounted Monte-Carlo sums
    chain_next = np.concatenate([values[1:], next_values[-1:]], axis=0)
    _, ret1 = compute_gae(rewards, values, chain_next, no, no, GAMMA, 1.0)
    expected = np.zeros_like(rewards)
    running = chain_next[-1]
    for t in reversed(range(6)):
        running = rewards[t] + GAMMA * running
        expected[t] = running
    np.testing.assert_allclose(ret1, expected)


@pytest.mark.parametrize("n", [1, 3])
def test_environments_are_independent(n):
    rewards = np.tile(REWARDS, (1, n))
    values = np.tile(VALUES, (1, n))
    no = np.zeros((3, n), dtype=bool)
    next_values = successor_values(values, np.tile(LAST_VALUE, n), np.zeros_like(values), no)
    adv, _ = compute_gae(rewards, values, next_values, no, no, GAMMA, LAM)
    for i in range(n):
        np.testing.assert_allclose(adv[:, i], [1.942592, 1.5036, 0.88])
