"""The run's Fast DDS settings: UDP on the loopback by default, shared memory on request."""

import os

import pytest

from formation_broadcast import transport
from formation_broadcast.transport import PROFILE_VARIABLE, RANGE_VARIABLE


def test_udp_stays_on_the_loopback_with_subnet_discovery():
    # LOCALHOST would make rmw_fastrtps replace the profile's transports with shared memory.
    env = transport.environment('udp', False, '/cfg', user_profile='/mine.xml')
    assert env == {PROFILE_VARIABLE: '/cfg/fastdds_udp_localhost.xml', RANGE_VARIABLE: 'SUBNET'}


def test_udp_across_hosts_uses_the_network_profile():
    assert transport.environment('udp', True, '/cfg') == {
        PROFILE_VARIABLE: '/cfg/fastdds_udp.xml', RANGE_VARIABLE: 'SUBNET'}


def test_shared_memory_keeps_the_users_profile_and_the_host():
    assert transport.environment('shm', False, '/cfg', user_profile='/mine.xml') == {
        PROFILE_VARIABLE: '/mine.xml', RANGE_VARIABLE: 'LOCALHOST'}
    assert transport.environment('shm', True, '/cfg') == {
        PROFILE_VARIABLE: '/cfg/fastdds_discovery.xml', RANGE_VARIABLE: 'SUBNET'}


def test_unknown_transport_is_named():
    with pytest.raises(ValueError, match=r"transport must be one of udp, shm, got 'tcp'"):
        transport.environment('tcp', False, '/cfg')


def test_installed_profiles_exist_and_main_prints_exports(capsys):
    for name in ('fastdds_udp_localhost.xml', 'fastdds_udp.xml', 'fastdds_discovery.xml'):
        assert os.path.isfile(os.path.join(transport.default_config_dir(), name))
    assert transport.main(['--config', '/c d']) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"export {PROFILE_VARIABLE}='/c d/fastdds_udp_localhost.xml'",
        f'export {RANGE_VARIABLE}=SUBNET']
