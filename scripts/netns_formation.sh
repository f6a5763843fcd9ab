#!/usr/bin/env bash
# The formation split over two hosts, emulated on one machine with two network namespaces
# joined by a veth pair: the leader (robot + trajectory) in `omni_a` (10.77.0.1), everything
# else in `omni_b` (10.77.0.2). Fast DDS talks UDPv4 only (no shared memory), discovery over
# the subnet: the recipe for a real multi-machine run, where each machine runs its share.
#
#   sudo scripts/netns_formation.sh [--duration S] [--out DIR]
#
# Needs root and iproute2. Removes the namespaces at the end. Prints the run's summary and the
# leader-broadcast -> follower-reference hop latency measured from the bag.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; }

duration=20; out="$ROOT/runs/$(date +%Y%m%d-%H%M%S)-netns"
while [[ $# -gt 0 ]]; do
    case "$1" in
        --duration) duration="${2:?--duration needs seconds}"; shift 2 ;;
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "netns_formation: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
    esac
done
[[ $EUID -eq 0 ]] || { echo "netns_formation: needs root (ip netns)" >&2; exit 2; }
command -v ip >/dev/null || { echo "netns_formation: needs iproute2 (ip)" >&2; exit 2; }
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi

cleanup() { ip netns del omni_a 2>/dev/null || true; ip netns del omni_b 2>/dev/null || true; }
# Bytes through the veth: the proof that the two sides talked over the (emulated) network.
veth_bytes() { ip -n omni_a -s -j link show omni_veth_a | python3 -c \
    'import json, sys; s = json.load(sys.stdin)[0]["stats64"]; print(s["tx"]["bytes"], s["rx"]["bytes"])'; }
trap cleanup EXIT
cleanup
ip netns add omni_a
ip netns add omni_b
ip link add omni_veth_a type veth peer name omni_veth_b
ip link set omni_veth_a netns omni_a
ip link set omni_veth_b netns omni_b
for side in a b; do
    address="10.77.0.$([[ $side == a ]] && echo 1 || echo 2)/24"
    ip -n "omni_$side" addr add "$address" dev "omni_veth_$side"
    ip -n "omni_$side" link set lo up
    ip -n "omni_$side" link set "omni_veth_$side" up
    # Discovery is multicast (239.255.0.1): route it over the veth.
    ip -n "omni_$side" route add 224.0.0.0/4 dev "omni_veth_$side"
done

export OMNI_NETNS=omni_a OMNI_NETNS_NODES="leader leader_trajectory"
echo "[netns] leader + trajectory in omni_a (10.77.0.1), the rest in omni_b (10.77.0.2)," \
     "UDPv4"
status=0
# --network on with the default --transport udp: fastdds_udp.xml (UDPv4 only, subnet discovery).
ip netns exec omni_b "$ROOT/scripts/run_formation.sh" --scenario circle --duration "$duration" \
    --network on --out "$out" || status=$?
read -r sent received < <(veth_bytes)
echo "[netns] omni_a sent $sent bytes and received $received bytes over the veth"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
python -m formation_broadcast.hop_latency "$out/bag" --json "$out/hop_latency.json" || status=$?
exit $status
