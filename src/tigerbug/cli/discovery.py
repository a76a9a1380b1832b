"""Who can see and command the robot: ROS 2 discovery settings for `tigerbug up`.

ROS 2 Jazzy decides how far a node looks for others from two environment variables, read by
rcl when a node starts:

- ``ROS_AUTOMATIC_DISCOVERY_RANGE``: ``SUBNET`` (the default when unset: every host reached by
  multicast on the subnet), ``LOCALHOST`` (only this host), ``OFF`` (no other node, not even on
  this host), ``SYSTEM_DEFAULT`` (the middleware's own configuration). Any other value is taken
  as ``LOCALHOST`` (rcl warns).
- ``ROS_STATIC_PEERS``: ``;``-separated hosts (names or IPv4 addresses) this node contacts by
  unicast in addition to its range (ignored with ``OFF``).
- The deprecated ``ROS_LOCALHOST_ONLY=1`` still wins over both (range ``LOCALHOST``, no peers).

Caveat measured with rmw_fastrtps (the default RMW): ``LOCALHOST`` only limits where a node
*looks*; its sockets still accept discovery on every interface, so a node on another host that
names this host in *its* ``ROS_STATIC_PEERS`` discovers and commands it anyway (the ROS 2
"Improved Dynamic Discovery" tables say the same). ``localhost_env`` therefore also gives Fast
DDS a profile whose UDP transport is bound to 127.0.0.1 (and shared memory): then nothing
outside this host reaches the nodes. With ``--peers`` the robot contacts only the named hosts,
but any host that names the robot in its own ROS_STATIC_PEERS is answered too: discovery settings
are not access control (that is SROS2's job, or a firewall's).

ROS-free: environment mappings and a file, nothing else.
"""
from __future__ import annotations

import ipaddress
import os
import socket
from pathlib import Path
from typing import Mapping, Sequence

RANGES = ('SUBNET', 'LOCALHOST', 'OFF', 'SYSTEM_DEFAULT')
RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PEERS_VAR = 'ROS_STATIC_PEERS'
LOCALHOST_ONLY_VAR = 'ROS_LOCALHOST_ONLY'
PROFILE_VAR = 'FASTRTPS_DEFAULT_PROFILES_FILE'     # the variable Fast DDS 2.x reads
PROFILE_NAME = 'tigerbug-localhost.xml'
FASTRTPS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
MAX_PEER_LENGTH = 255                              # rmw: RMW_DISCOVERY_OPTIONS_STATIC_PEERS_MAX_LENGTH - 1

LOOPBACK_PROFILE = '''\
<?xml version="1.0" encoding="UTF-8" ?>
<!-- Written by `tigerbug up --localhost`: Fast DDS transports bound to this host only. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tigerbug_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <!-- participants per host it looks for: as many as rmw_fastrtps' LOCALHOST range -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>tigerbug_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="tigerbug_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>tigerbug_loopback_udp</transport_id>
          <transport_id>tigerbug_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
'''


def effective(env: Mapping[str, str]) -> tuple[str, tuple[str, ...], str]:
    """(range, static peers, how the range was decided) as rcl will see ``env``."""
    if env.get(LOCALHOST_ONLY_VAR, '') == '1':
        return 'LOCALHOST', (), f'{LOCALHOST_ONLY_VAR}=1 (deprecated; it overrides {RANGE_VAR} and {PEERS_VAR})'
    raw = env.get(RANGE_VAR, '')
    if raw == '':
        rng, how = 'SUBNET', f'{RANGE_VAR} unset: the ROS 2 Jazzy default'
    elif raw in RANGES:
        rng, how = raw, f'{RANGE_VAR}={raw}'
    else:
        rng, how = 'LOCALHOST', f'{RANGE_VAR}={raw!r} is not one of {", ".join(RANGES)}: rcl takes LOCALHOST'
    peers = () if rng == 'OFF' else tuple(p for p in env.get(PEERS_VAR, '').split(';') if p.strip())
    return rng, peers, how


def who_can_reach(env: Mapping[str, str]) -> str:
    """Which hosts can see and command nodes started with ``env`` (see the module docstring)."""
    rng, peers, _ = effective(env)
    if rng == 'OFF':
        return 'no other process can see or command this robot'
    if rng == 'SYSTEM_DEFAULT':
        return "the middleware's own configuration decides who can see and command this robot"
    if rng == 'LOCALHOST' and not peers and loopback_bound(env):
        return 'only this host can see and command this robot'
    hosts = 'any host on this subnet (multicast)' if rng == 'SUBNET' else 'this host'
    if peers:
        hosts += f', the static peers {", ".join(peers)}'
    return f'{hosts} and any host that names this one in its {PEERS_VAR} can see and command this robot'


def loopback_bound(env: Mapping[str, str]) -> bool:
    """Fast DDS is given the loopback-only profile of ``localhost_env``."""
    return (env.get('RMW_IMPLEMENTATION', '') in FASTRTPS_RMWS
            and Path(env.get(PROFILE_VAR, '')).name == PROFILE_NAME)


def describe(env: Mapping[str, str]) -> str:
    """One line: the domain, the discovery range and peers, and who can therefore reach the robot."""
    rng, peers, how = effective(env)
    bound = ', Fast DDS bound to 127.0.0.1' if loopback_bound(env) else ''
    return (f"discovery: ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID') or '0 (unset)'}, range {rng} ({how}{bound}), "
            f"static peers: {'; '.join(peers) if peers else 'none'} -- {who_can_reach(env)}")


def parse_peers(text: str) -> list[str]:
    """``HOST,HOST,...`` -> the hosts; ValueError naming a bad or unresolvable one.

    Each is an IPv4 address or a host name that resolves to one (rmw_fastrtps refuses to start a
    node whose peer does not resolve, so it is checked here, once, with a clear message)."""
    peers = [p.strip() for p in text.split(',')]
    if not text.strip() or any(not p for p in peers):
        raise ValueError(f'--peers {text!r}: give HOST[,HOST...] (names or IPv4 addresses, no empty entries)')
    for p in peers:
        if len(p) > MAX_PEER_LENGTH or any(c in p for c in ';: \t'):
            raise ValueError(f'--peers: {p!r} is not a host name or IPv4 address')
        try:
            ipaddress.IPv4Address(p)
            continue
        except ValueError:
            pass
        try:
            socket.getaddrinfo(p, None, socket.AF_INET)
        except (socket.gaierror, UnicodeError) as exc:
            raise ValueError(f'--peers: cannot resolve {p!r} to an IPv4 address ({exc})') from None
    if len(set(peers)) != len(peers):
        raise ValueError(f'--peers {text!r} names a host twice')
    return peers


def _base(env: Mapping[str, str]) -> dict[str, str]:
    out = dict(env)
    out.pop(LOCALHOST_ONLY_VAR, None)
    return out


def localhost_env(env: Mapping[str, str], workdir: str | os.PathLike) -> dict[str, str]:
    """``env`` for `--localhost`: range LOCALHOST, no static peers, and (rmw_fastrtps) the loopback
    profile written to ``<workdir>/tigerbug-localhost.xml``. ValueError if a Fast DDS profile of
    the user's would be replaced."""
    out = _base(env)
    out[RANGE_VAR] = 'LOCALHOST'
    out.pop(PEERS_VAR, None)
    if out.get('RMW_IMPLEMENTATION', '') in FASTRTPS_RMWS:
        if out.get(PROFILE_VAR):
            raise ValueError(f'--localhost binds Fast DDS to 127.0.0.1 with a profile of its own, but '
                             f'{PROFILE_VAR}={out[PROFILE_VAR]} is set: unset it, or keep your profile and '
                             f'set {RANGE_VAR}=LOCALHOST yourself (then a host that names this one in its '
                             f'{PEERS_VAR} can still reach the robot)')
        path = Path(workdir) / PROFILE_NAME
        path.write_text(LOOPBACK_PROFILE)
        out[PROFILE_VAR] = str(path)
    return out


def peers_env(env: Mapping[str, str], peers: Sequence[str]) -> dict[str, str]:
    """``env`` for `--peers`: range LOCALHOST (no multicast) and ``ROS_STATIC_PEERS`` = ``peers``."""
    out = _base(env)
    out[RANGE_VAR] = 'LOCALHOST'
    out[PEERS_VAR] = ';'.join(peers)
    return out


def rmw_note(env: Mapping[str, str]) -> str | None:
    """A warning when --localhost cannot bind the transports (an RMW other than Fast DDS)."""
    rmw = env.get('RMW_IMPLEMENTATION', '')
    if rmw in FASTRTPS_RMWS:
        return None
    return (f'RMW_IMPLEMENTATION={rmw}: --localhost sets {RANGE_VAR}=LOCALHOST only; whether hosts '
            f'that name this one in their {PEERS_VAR} can still reach it depends on {rmw}')
