"""Leader succession: hand-walked sequences of broadcast ages."""

import pytest

from formation_broadcast.handover import HandoverConfigError, LeaderSuccession


def heard(**stamps):
    return dict(stamps)


def test_no_handover_while_the_leader_is_fresh_or_was_never_heard():
    s = LeaderSuccession('leader', ['f1', 'f2'], 1.0)
    assert s.update(10.0, heard(f1=10.0, f2=10.0)) is None  # leader never heard: start-up
    assert s.update(10.0, heard(leader=9.0, f1=10.0)) is None  # exactly 1.0 s: still fresh
    assert s.leader == 'leader' and s.changes == []


def test_a_never_heard_leader_is_replaced_after_the_start_up_grace():
    s = LeaderSuccession('leader', ['f1'], 1.0, started_s=100.0, startup_grace_s=5.0)
    assert s.update(105.9, heard(f1=105.9)) is None  # 0.9 s after the grace
    change = s.update(106.1, heard(f1=106.1))
    assert (change.leader, change.reason) == ('f1', 'leader silent for 1.10 s')


def test_the_grace_starts_at_the_first_clock_reading_not_at_construction():
    # Under simulated time a node is built while its clock reads 0; /clock then says 1.7e9.
    s = LeaderSuccession('leader', ['f1'], 1.0, started_s=None, startup_grace_s=5.0)
    s.start(1.7e9)
    assert s.update(1.7e9 + 0.1, heard(f1=1.7e9 + 0.1)) is None  # not handed over at once
    assert s.update(1.7e9 + 6.1, heard(f1=1.7e9 + 6.1)).leader == 'f1'


def test_silent_leader_goes_to_the_first_fresh_successor_in_order():
    s = LeaderSuccession('leader', ['f1', 'f2'], 1.0)
    change = s.update(10.0, heard(leader=8.9, f1=9.98, f2=9.99))
    assert (change.previous, change.leader) == ('leader', 'f1')
    assert change.reason == 'leader silent for 1.10 s'
    assert change.describe() == 'leader -> f1 (leader silent for 1.10 s) at 10.000 s'
    assert s.leader == 'f1'


def test_a_silent_first_successor_is_skipped_and_a_silent_successor_is_replaced():
    s = LeaderSuccession('leader', ['f1', 'f2'], 1.0)
    assert s.update(10.0, heard(leader=8.0, f1=8.5, f2=9.9)).leader == 'f2'
    # f2 falls silent too; f1 is fresh again: it is next in line.
    assert s.update(20.0, heard(leader=8.0, f1=19.9, f2=18.0)).leader == 'f1'
    assert [c.leader for c in s.changes] == ['f2', 'f1']


def test_nobody_fresh_means_no_change():
    s = LeaderSuccession('leader', ['f1'], 1.0)
    assert s.update(10.0, heard(leader=5.0, f1=5.0)) is None
    assert s.leader == 'leader'


def test_returning_leader_resumes_or_the_successor_stays():
    resume = LeaderSuccession('leader', ['f1'], 1.0, on_return='resume')
    stay = LeaderSuccession('leader', ['f1'], 1.0, on_return='stay')
    for s in (resume, stay):
        assert s.update(10.0, heard(leader=8.0, f1=10.0)).leader == 'f1'
    back = heard(leader=15.0, f1=15.0)
    change = resume.update(15.01, back)
    assert (change.previous, change.leader, change.reason) == ('f1', 'leader', 'leader is back')
    assert stay.update(15.01, back) is None and stay.leader == 'f1'
    # With 'stay', the original leader is never chosen again, even when f1 falls silent.
    assert stay.update(30.0, heard(leader=30.0, f1=20.0)) is None


def test_empty_successors_disable_handover():
    s = LeaderSuccession('leader', [''], 1.0)
    assert s.update(100.0, heard(leader=0.0, f1=100.0)) is None


@pytest.mark.parametrize('kwargs, message', [
    (dict(on_return='maybe'), "leader_return must be one of \\('resume', 'stay'\\), got 'maybe'"),
    (dict(handover_timeout=0.0), 'handover_timeout must be > 0, got 0.0'),
    (dict(successors=['leader']), "successors must not name the leader 'leader'"),
    (dict(successors=['f1', 'f1']), "successors has duplicates: \\['f1', 'f1'\\]"),
])
def test_bad_configuration_is_rejected_with_its_name(kwargs, message):
    args = dict(original='leader', successors=['f1'], handover_timeout=1.0)
    args.update(kwargs)
    with pytest.raises(HandoverConfigError, match=message):
        LeaderSuccession(args.pop('original'), args.pop('successors'),
                         args.pop('handover_timeout'), **args)
