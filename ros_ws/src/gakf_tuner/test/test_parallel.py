"""Study cells on worker processes give the numbers they give in one process."""

from functools import partial

import pytest

from gakf_tuner.ablation import cell_rows
from gakf_tuner.artifact import load_artifact
from gakf_tuner.parallel import parallel_map
from gakf_tuner.tuner_node import default_artifact


def test_ablation_cells_on_two_workers_equal_the_cells_in_one_process():
    artifact, _ = load_artifact(default_artifact())
    work = partial(cell_rows, artifact=artifact, replications=2, duration=1.0, seed=4,
                   steady_from_s=0.5)
    cells = [('circle', 'on', 'nominal'), ('daisy', 'on', 'lag_0.1s')]
    serial = parallel_map(work, cells, jobs=1)
    assert parallel_map(work, cells, jobs=2) == serial
    assert [row['plant'] for row in serial[1]] == ['lag_0.1s'] * len(serial[1])
    assert len({row['leader_rms_m_mean'] for row in serial[0]}) > 1  # the variants differ


def test_jobs_below_one_are_refused():
    with pytest.raises(ValueError, match='jobs must be >= 1, got 0'):
        parallel_map(abs, [1], jobs=0)
