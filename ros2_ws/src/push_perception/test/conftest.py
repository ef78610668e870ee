"""Fixtures of push_perception's tests: recordings the package generates itself."""

import pytest


@pytest.fixture(scope='session')
def recordings(tmp_path_factory):
    """Folder with the three synthetic recordings of ``record_synthetic_scenes``.

    ``separated_3``, ``touching_pair``, ``clutter_6`` (rosbag2 MCAP + ground-truth JSON),
    written by the package's own recorder with its defaults: the same content as the
    repository's committed tests/data recordings, which the whole-graph tests replay.
    """
    from push_perception import record_synthetic
    out = tmp_path_factory.mktemp('recordings')
    assert record_synthetic.main(['--out', str(out)]) == 0
    return out
