import math

import numpy as np
import pytest

from formation_broadcast.markers import Trail, footprint, formation_polygon, heading_arrow
from formation_broadcast.monitor_node import TrailMessage, markers_message


def test_footprint_is_a_closed_circle_starting_on_the_heading():
    points = footprint(np.array([1.0, 2.0, math.pi / 2]), 0.25, segments=4)
    np.testing.assert_allclose(points, [[1.0, 2.25], [0.75, 2.0], [1.0, 1.75], [1.25, 2.0],
                                        [1.0, 2.25]], atol=1e-12)


def test_heading_arrow_and_polygon():
    np.testing.assert_allclose(heading_arrow(np.array([1.0, 1.0, math.pi]), 0.5),
                               [[1.0, 1.0], [0.5, 1.0]], atol=1e-12)
    polygon = formation_polygon([np.array([0.0, 0.0, 0.0]), np.array([-1.0, 0.6, 0.0]),
                                 np.array([-1.0, -0.6, 0.0])])
    np.testing.assert_allclose(polygon, [[0, 0], [-1, 0.6], [-1, -0.6], [0, 0]])


def test_trail_is_bounded_and_skips_a_standing_robot():
    trail = Trail(3, min_step=0.01)
    kept = [trail.add(np.array([x, 0.0, 0.0])) for x in (0.0, 0.005, 0.02, 0.04, 0.06)]
    assert kept == [True, False, True, True, True]
    np.testing.assert_allclose(trail.points(), [[0.02, 0.0], [0.04, 0.0], [0.06, 0.0]])
    assert Trail(5).points().shape == (0, 2)
    with pytest.raises(ValueError, match='trail length must be >= 2, got 1'):
        Trail(1)


def test_markers_message_skips_robots_not_heard_yet():
    from builtin_interfaces.msg import Time
    trails = {name: TrailMessage(2) for name in ('leader', 'follower_1')}
    poses = {'leader': np.array([1.0, 0.0, 0.0])}
    for x in (0.5, 0.8, 1.0):
        trails['leader'].add(np.array([x, 0.0, 0.0]))
    message = markers_message(Time(sec=3), poses, None, trails, ['leader', 'follower_1'])
    assert [(m.ns, m.id) for m in message.markers] == [
        ('footprint', 0), ('heading', 0), ('name', 0), ('trail', 0)]
    assert message.markers[0].header.stamp.sec == 3
    assert message.markers[0].points[0].x == pytest.approx(1.25)
    assert [p.x for p in message.markers[3].points] == [0.8, 1.0]  # the trail, bounded
    assert message.markers[3].points[1] is trails['leader'].messages[1]  # made once


def test_foxglove_layout_draws_the_markers_in_world_and_plots_published_topics():
    import json
    import os
    import re
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..', '..', '..'))
    with open(os.path.join(root, 'docs', 'foxglove', 'formation.json'), encoding='utf-8') as f:
        layout = json.load(f)
    panels = layout['configById']
    three_d = [config for name, config in panels.items() if name.startswith('3D!')]
    assert len(three_d) == 1
    assert three_d[0]['followTf'] == 'world'
    assert three_d[0]['topics'] == {'/formation/markers': {'visible': True}}
    shown = json.dumps(layout['layout'])
    assert all(name in shown for name in panels)
    topics = {re.match(r'(/[^.]+)\.', path['value']).group(1)
              for name, config in panels.items() if name.startswith('Plot!')
              for path in config['paths']}
    assert topics == {'/follower_1/formation_error', '/follower_2/formation_error',
                      '/leader/gains', '/follower_1/gains', '/follower_2/gains'}
    assert panels['DiagnosticSummary!health']['topicToRender'] == '/diagnostics'
