"""tigerbug.cli.discovery: the discovery settings `tigerbug up` gives its nodes, and what it says
about them (ROS-free; the behaviour across a real network: tigerbug_driver/test/test_driver_network.py)."""
import pytest

from tigerbug.cli import discovery


def test_effective_range_reads_the_environment_as_rcl_does():
    assert discovery.effective({})[:2] == ('SUBNET', ())
    assert discovery.effective({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': 'a;;b '})[:2] \
        == ('LOCALHOST', ('a', 'b '))
    assert discovery.effective({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'ROS_STATIC_PEERS': 'a'})[:2] == ('OFF', ())
    rng, _, how = discovery.effective({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'subnet'})
    assert rng == 'LOCALHOST' and 'rcl takes LOCALHOST' in how          # rcl's rule for a bad value
    rng, peers, how = discovery.effective({'ROS_LOCALHOST_ONLY': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
                                           'ROS_STATIC_PEERS': 'x'})
    assert (rng, peers) == ('LOCALHOST', ()) and 'deprecated' in how


def test_describe_says_who_can_reach_the_robot():
    line = discovery.describe({'ROS_DOMAIN_ID': '7'})
    assert line.startswith('discovery: ROS_DOMAIN_ID=7, range SUBNET (ROS_AUTOMATIC_DISCOVERY_RANGE unset')
    assert 'any host on this subnet' in line
    # LOCALHOST alone is not "only this host": a host naming this one as a static peer gets in
    line = discovery.describe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert 'this host and any host that names this one in its ROS_STATIC_PEERS' in line
    assert 'ROS_DOMAIN_ID=0 (unset)' in line
    assert 'no other process' in discovery.describe({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'})


def test_localhost_env_binds_fast_dds_to_loopback(tmp_path):
    env = discovery.localhost_env({'ROS_STATIC_PEERS': 'x', 'ROS_LOCALHOST_ONLY': '1', 'KEEP': '1'}, tmp_path)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST' and env['KEEP'] == '1'
    assert 'ROS_STATIC_PEERS' not in env and 'ROS_LOCALHOST_ONLY' not in env
    profile = tmp_path / discovery.PROFILE_NAME
    assert env[discovery.PROFILE_VAR] == str(profile)
    xml = profile.read_text()
    assert '<address>127.0.0.1</address>' in xml and '<useBuiltinTransports>false</useBuiltinTransports>' in xml
    assert 'only this host can see and command this robot' in discovery.describe(env)
    assert discovery.rmw_note(env) is None
    # a profile of the user's is not silently replaced
    with pytest.raises(ValueError, match='FASTRTPS_DEFAULT_PROFILES_FILE=/mine.xml is set'):
        discovery.localhost_env({discovery.PROFILE_VAR: '/mine.xml'}, tmp_path)
    # another RMW: the range only, and a warning
    other = discovery.localhost_env({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, tmp_path / 'x')
    assert discovery.PROFILE_VAR not in other and 'rmw_cyclonedds_cpp' in discovery.rmw_note(other)
    assert 'only this host' not in discovery.describe(other)


def test_peers_are_checked_and_become_static_peers():
    assert discovery.parse_peers('10.0.0.2, 127.0.0.1') == ['10.0.0.2', '127.0.0.1']
    assert discovery.parse_peers('localhost') == ['localhost']
    for bad in ('', ',', '10.0.0.2,', 'a;b', 'host:7400', '10.0.0.2,10.0.0.2', 'x' * 300):
        with pytest.raises(ValueError):
            discovery.parse_peers(bad)
    # (an unresolvable name is refused too; not tried here: it would ask the machine's DNS server)
    env = discovery.peers_env({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_LOCALHOST_ONLY': '1'},
                              ['10.0.0.2', 'laptop'])
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST' and env['ROS_STATIC_PEERS'] == '10.0.0.2;laptop'
    assert 'ROS_LOCALHOST_ONLY' not in env
    assert 'the static peers 10.0.0.2, laptop' in discovery.describe(env)
