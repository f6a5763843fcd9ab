import numpy as np
import pytest

from formation_broadcast.formation import Offset, follower_reference, virtual_leader
from gakf_tuner.formation_sim import line_offsets
from gakf_tuner.network_sim import (LossyLinks, NetworkCase, consensus_reference, neighbours,
                                    simulate_network)

GAINS = ((4.0,) * 3, (0.0,) * 3, (0.0,) * 3)


def test_neighbour_tables():
    assert neighbours('line', 5) == {1: (0, 2), 2: (1, 3), 3: (2, 4), 4: (3,)}
    assert neighbours('ring', 5) == {1: (0, 2, 4), 2: (1, 3), 3: (2, 4), 4: (1, 3)}
    assert neighbours('line', 5, 'all') == {1: (0, 2), 2: (0, 1, 3), 3: (0, 2, 4), 4: (0, 3)}
    assert neighbours('ring', 5, 'all') == {1: (0, 2, 4), 2: (0, 1, 3), 3: (0, 2, 4),
                                            4: (0, 1, 3)}
    assert neighbours('ring', 3) == {1: (0, 2), 2: (1,)}
    with pytest.raises(ValueError, match="topology must be one of line, ring, got 'star'"):
        neighbours('star', 5)
    with pytest.raises(ValueError, match="pinned must be one of first, all, got 'none'"):
        neighbours('line', 5, 'none')


def test_virtual_leader_inverts_the_slot():
    leader, velocity = np.array([0.4, -0.2, 2.9]), np.array([0.1, 0.2, 0.35])
    for offset in (Offset(-1.0, 0.6, 0.3), Offset(-1.0, 0.6, 0.3, 'world')):
        slot, slot_velocity = follower_reference(leader, velocity, offset)
        pose, rate = virtual_leader(slot, slot_velocity, offset)
        np.testing.assert_allclose(pose, leader, atol=1e-12)
        np.testing.assert_allclose(rate, velocity, atol=1e-12)


def test_consensus_reference_of_a_formation_in_its_slots_is_each_slot():
    places = (None,) + line_offsets(3)
    leader, velocity = np.array([[1.0, 2.0, 0.7]]), np.array([[0.1, 0.2, 0.05]])
    slots = [follower_reference(leader, velocity, p) for p in places[1:]]
    poses = np.stack([leader] + [s for s, _ in slots], axis=1)          # (R, sender, 3)
    rates = np.stack([velocity] + [v for _, v in slots], axis=1)
    heard = np.repeat(poses[:, None], 4, axis=1), np.repeat(rates[:, None], 4, axis=1)
    for follower, listens_to in neighbours('line', 4, 'all').items():
        pose, rate = consensus_reference(*heard, follower, listens_to, places)
        np.testing.assert_allclose(pose, slots[follower - 1][0], atol=1e-12)
        np.testing.assert_allclose(rate, slots[follower - 1][1], atol=1e-12)


def test_links_deliver_late_and_move_held_messages_forward_by_their_age():
    start = np.zeros((1, 2, 3))
    velocity = np.ones((1, 2, 3))
    links = LossyLinks(start, velocity, lag=2, loss=0.0, dt=0.1, rng=np.random.default_rng(0))
    pose, _ = links.heard(0)
    np.testing.assert_allclose(pose, 0.0)
    links.send(np.full((1, 2, 3), 5.0), 2 * velocity)
    links.send(np.full((1, 2, 3), 7.0), 3 * velocity)
    pose, rate = links.heard(2)          # the step-0 message, two steps old
    np.testing.assert_allclose(pose, 0.2)
    np.testing.assert_allclose(rate, 1.0)
    links.send(np.full((1, 2, 3), 9.0), velocity)
    pose, rate = links.heard(3)          # the step-1 message
    np.testing.assert_allclose(pose, 5.0 + 2 * 0.1 * 2.0)
    np.testing.assert_allclose(rate, 2.0)


def test_lost_messages_leave_the_last_one_held():
    links = LossyLinks(np.zeros((2000, 2, 3)), np.zeros((2000, 2, 3)), lag=0, loss=0.2,
                       dt=0.02, rng=np.random.default_rng(1))
    links.send(np.ones((2000, 2, 3)), np.zeros((2000, 2, 3)))
    pose, _ = links.heard(1)
    stale = np.mean(pose[..., 0] == 0.0)
    assert stale == pytest.approx(0.2, abs=0.02)


def test_two_robots_consensus_is_the_broadcast():
    case = NetworkCase(robots=2, delay_s=0.04, loss=0.2, noise=True, duration_s=12.0,
                       steady_from_s=4.0)
    broadcast = simulate_network(case, 'broadcast', 2, 3, gains=GAINS)
    consensus = simulate_network(case, 'consensus', 2, 3, gains=GAINS)
    np.testing.assert_allclose(consensus['max_rms_m'], broadcast['max_rms_m'], rtol=1e-9)


def test_delay_and_hops_cost_formation_error():
    def worst(robots, delay, controller, pinned='first'):
        case = NetworkCase(robots=robots, delay_s=delay, duration_s=20.0, steady_from_s=8.0)
        return simulate_network(case, controller, 1, 0, gains=GAINS, pinned=pinned)[
            'max_rms_m'][0]
    assert worst(3, 0.1, 'broadcast') > 3 * worst(3, 0.0, 'broadcast')
    # Pinned to the first follower, the last of five hears the leader three hops away.
    assert worst(5, 0.0, 'consensus') > 5 * worst(5, 0.0, 'consensus', 'all')
    assert worst(5, 0.0, 'broadcast') == pytest.approx(worst(3, 0.0, 'broadcast'), rel=0.05)


def test_bad_cases_are_refused():
    with pytest.raises(ValueError, match='loss must be in'):
        NetworkCase(loss=1.0)
    with pytest.raises(ValueError, match='delay_s must be >= 0'):
        NetworkCase(delay_s=-0.1)
    with pytest.raises(ValueError, match="controller must be one of broadcast, consensus"):
        simulate_network(NetworkCase(), 'flocking', 1, 0, gains=GAINS)
