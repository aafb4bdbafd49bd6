# SPDX-License-Identifier: Apache-2.0
"""DDS on this machine only, in a domain nobody else uses (ROS-free: no rclpy import).

Loopback only. `rmw_fastrtps` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST sends discovery to
127.0.0.1 only, but it appends an unrestricted UDPv4 transport to the participant, which
binds sockets on 0.0.0.0 and on every interface's address (eth0). The Fast DDS profile
`config/fastdds_localhost.xml` does what LOCALHOST does (initial peer 127.0.0.1, no multicast
locators) with its own transports: UDPv4 allowed on 127.0.0.1 only, and shared memory. The
rmw takes a profile's transports as they are only with the range SYSTEM_DEFAULT, so
`localhost_env` sets that, and falls back to LOCALHOST where the profile is missing. Fast DDS
2.x (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE, 3.x (Kilted) FASTDDS_DEFAULT_PROFILES_FILE,
and rmw_fastrtps on 3.x warns at every start when the old name is set: only the one that the
installed Fast DDS reads is set.

Free domains. A Fast DDS (or any RTPS) participant of domain d binds UDP ports in
[7400 + 250 d, 7400 + 250 d + 250) (RTPS 9.6.1.1: PB 7400, DG 250, PG 2, offsets 0, 1, 10,
11), so the bound ports in /proc/net/udp and udp6 tell which domains are in use on this
machine (this network namespace). `pick_domain` takes the first free one from a start.
`claim` binds a port of the band no participant uses (offset 9), so that a second picker
skips the domain before the first one's nodes are up.

    python -m lbcs_ros.ros.dds env [--from N]   export lines for a shell (scripts/ros_env.sh)
    python -m lbcs_ros.ros.dds in-use           the domains in use, one a line
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import ipaddress
import os
import shlex
import socket
import sys
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from lbcs_ros.io.share import share_file

PROFILE = ("config", "fastdds_localhost.xml")
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
_FAST_DDS_2_DISTROS = ("humble", "iron", "jazzy")
# Peers or a discovery server named here would be contacted even in LOCALHOST mode.
FOREIGN_DISCOVERY = ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER", "ROS_LOCALHOST_ONLY")

PORT_BASE, DOMAIN_GAIN = 7400, 250
CLAIM_OFFSET = 9  # offsets 2..9 of a domain's band are unused by RTPS
# ROS 2's safe domains on Linux start at 0, but 0 is everyone's default; up to 100 every port
# of the band is below the ephemeral range (32768), so no random socket looks like a domain.
FIRST_DOMAIN, LAST_DOMAIN = 1, 100


class DomainError(Exception):
    """No free domain on this machine; the message is one line."""


@dataclass(frozen=True)
class UdpSocket:
    address: str  # the local address, e.g. 127.0.0.1, 0.0.0.0, ::
    port: int
    inode: int

    @property
    def loopback(self) -> bool:
        ip = ipaddress.ip_address(self.address)
        if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
            ip = ip.ipv4_mapped
        return ip.is_loopback


def profile_path() -> Path:
    return share_file(*PROFILE)


def profile_variables(env: Mapping[str, str] | None = None) -> tuple[str, ...]:
    """The profile variable(s) the installed Fast DDS reads: the PyPI wheels' version, else
    ROS_DISTRO's (a sourced ROS 2 install), else both."""
    for wheel, name in (("ros-fastdds", PROFILE_VARIABLES[1]),
                        ("ros-fastrtps", PROFILE_VARIABLES[0])):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            importlib.metadata.version(wheel)
            return (name,)
    distro = (os.environ if env is None else env).get("ROS_DISTRO", "")
    if distro:
        return PROFILE_VARIABLES[:1] if distro in _FAST_DDS_2_DISTROS else PROFILE_VARIABLES[1:]
    return PROFILE_VARIABLES


def localhost_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """`base` (default os.environ) with DDS bound to and talking on loopback only."""
    env = dict(os.environ if base is None else base)
    for name in (*FOREIGN_DISCOVERY, *PROFILE_VARIABLES):
        env.pop(name, None)
    profile = profile_path()
    if loopback_only(profile):
        for name in profile_variables(env):
            env[name] = str(profile)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    else:  # an install without the profile: still loopback-only discovery
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def loopback_only(profile: Path) -> bool:
    """Whether `profile` is a Fast DDS profile that keeps a participant on 127.0.0.1.

    SYSTEM_DEFAULT without such a profile would be multicast on every interface, so the
    range is switched only for a file that parses and says: no builtin transports, every
    UDP transport allowed on 127.0.0.1 alone, initial peers on 127.0.0.1, no multicast.
    """
    try:
        root = ElementTree.parse(profile).getroot()
    except (OSError, ElementTree.ParseError):
        return False
    for element in root.iter():  # the schema's namespace is optional in Fast DDS profiles
        element.tag = element.tag.rpartition("}")[2]

    def texts(element: ElementTree.Element, path: str) -> list[str]:
        return [(e.text or "").strip() for e in element.iterfind(path)]

    udp = [d for d in root.iterfind(".//transport_descriptor")
           if texts(d, "type") and texts(d, "type")[0].startswith("UDP")]
    peers = texts(root, ".//initialPeersList//address")
    return (texts(root, ".//useBuiltinTransports") == ["false"] and bool(udp)
            and all(texts(d, "interfaceWhiteList/address") == ["127.0.0.1"] for d in udp)
            and bool(peers) and set(peers) == {"127.0.0.1"}
            and not root.findall(".//metatrafficMulticastLocatorList/locator")
            and not root.findall(".//defaultMulticastLocatorList/locator"))


def _address(hex_address: str) -> str:
    raw = bytes.fromhex(hex_address)  # /proc prints each 32-bit word in host (little) order
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return str(ipaddress.ip_address(words))


def udp_sockets(pids: list[int] | None = None) -> list[UdpSocket]:
    """The bound UDP sockets of this machine (IPv4 and IPv6), or of the processes `pids`."""
    inodes = None if pids is None else socket_inodes(pids)
    out = []
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                address, port = fields[1].split(":")
                found = UdpSocket(_address(address), int(port, 16), int(fields[9]))
                if inodes is None or found.inode in inodes:
                    out.append(found)
    return out


def socket_inodes(pids: list[int]) -> set[int]:
    """The inodes of the sockets the processes hold open (their /proc/PID/fd links)."""
    out = set()
    for pid in pids:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError, PermissionError):
            for fd in os.scandir(f"/proc/{pid}/fd"):
                with contextlib.suppress(OSError):
                    target = os.readlink(fd.path)
                    if target.startswith("socket:["):
                        out.add(int(target[8:-1]))
    return out


def domain_of_port(port: int) -> int | None:
    if port < PORT_BASE:
        return None
    return (port - PORT_BASE) // DOMAIN_GAIN


def domains_in_use(ports: Iterable[int] | None = None) -> set[int]:
    """The domains of which a participant (or a claim) holds a port on this machine (of
    `ports`, when given: the ports of one read of the socket table)."""
    if ports is None:
        ports = (s.port for s in udp_sockets())
    found = {domain_of_port(port) for port in ports}
    return {d for d in found if d is not None and d <= LAST_DOMAIN}


def candidates(start: int) -> Iterator[int]:
    """Every domain once, from `start` up, wrapping within FIRST_DOMAIN..LAST_DOMAIN."""
    span = LAST_DOMAIN - FIRST_DOMAIN + 1
    for i in range(span):
        yield FIRST_DOMAIN + (start - FIRST_DOMAIN + i) % span


def pick_domain(start: int, skip: set[int] | frozenset[int] = frozenset()) -> int:
    """The first domain from `start` that no participant on this machine uses, nor `skip`."""
    busy = domains_in_use() | set(skip)
    for domain in candidates(start):
        if domain not in busy:
            return domain
    raise DomainError(f"no free ROS domain in {FIRST_DOMAIN}..{LAST_DOMAIN}: "
                      f"all {len(busy)} are in use on this machine")


def claim_port(domain: int) -> int:
    """The port `claim` binds for `domain` (one RTPS leaves unused)."""
    return PORT_BASE + DOMAIN_GAIN * domain + CLAIM_OFFSET


def claim(domain: int) -> socket.socket | None:
    """Mark `domain` as in use for other pickers until the socket is closed (None: taken)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", claim_port(domain)))
    except OSError:
        sock.close()
        return None
    return sock


def _warn(message: str) -> str:
    return f"echo {shlex.quote('ros_env: ' + message)} >&2"


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lbcs_ros.ros.dds",
                                     description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    env = sub.add_parser("env", help="export lines: loopback-only DDS and a free domain "
                         "(an explicit ROS_DOMAIN_ID is kept)")
    env.add_argument("--from", dest="start", type=int, default=None,
                     help="first domain to try (default: from the process id and the time)")
    sub.add_parser("in-use", help="the domains in use on this machine")
    args = parser.parse_args(argv)
    if args.command == "in-use":
        print("\n".join(str(d) for d in sorted(domains_in_use())))
        return 0
    out = localhost_env({"ROS_DISTRO": os.environ.get("ROS_DISTRO", "")})
    out.pop("ROS_DISTRO")
    lines = [f"unset {' '.join((*FOREIGN_DISCOVERY, *PROFILE_VARIABLES))}"]
    lines += [f"export {name}={shlex.quote(value)}" for name, value in sorted(out.items())]
    if not os.environ.get("ROS_DOMAIN_ID"):
        start = args.start if args.start is not None else (os.getppid() + int(time.time())) % 100
        try:
            lines.append(f"export ROS_DOMAIN_ID={pick_domain(start)}")
        except DomainError as exc:
            lines.append(_warn(str(exc)))
    elif os.environ["ROS_DOMAIN_ID"].isdigit() and (
            int(os.environ["ROS_DOMAIN_ID"]) in domains_in_use()):
        lines.append(_warn(f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (yours) is in use "
                           "by another participant on this machine; unset it for a free one"))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(_main())
