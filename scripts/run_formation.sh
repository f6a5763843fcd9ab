#!/usr/bin/env bash
# Run a formation scenario: every node its own process, started with `ros2 run`.
#
#   scripts/run_formation.sh --scenario circle|daisy|line|figure_eight|waypoints|FILE.yaml
#                            [--duration S] [--noise on|off] [--out DIR] [--seed N]
#                            [--tuner on|fixed|off] [--artifact FILE] [--record on|off]
#                            [--loss P] [--delay S] [--jitter S] [--reorder on|off]
#                            [--handover on|off] [--network on|off] [--respawn on|off]
#                            [--transport udp|shm] [--namespace NAME] [--base sim|external]
#                            [--containers K]
#
# --loss/--delay/--jitter/--reorder put a seeded fault relay on the broadcast. DDS stays on
# this host (UDP whitelisted to 127.0.0.1; with shm, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
# unless --network on.
# --respawn on restarts a follower, tuner, trajectory or relay process that dies (the robots
# and the observers are never restarted; with --containers they are packed apart from the
# others, and a container restarts only without them); DIR/exits.tsv lists how every
# process ended. Each such process has a spare started ahead (omni_robot standby, one more
# Python process each) that takes its place, so a restart skips Python's start-up.
# --transport udp (default): Fast DDS over UDP only, on the loopback unless --network on;
# shm: its shared memory (faster, but a killed process can leave a port locked for seconds).
# --namespace NAME runs every node in /NAME (its topics /NAME/formation/odom, /NAME/leader/...,
# /NAME/diagnostics): two formations with different names share a ROS domain without hearing
# each other.
# --base external runs each robot as a base_sim node (plant and sensor behind body-frame
# cmd_vel and odom, as a ros2_control omni base) plus its robot node with base:=external.
# --containers K packs every node but the recorder into K container processes (balanced by
# each node kind's measured CPU, run_tools.NODE_COST; each node keeps its name, parameters
# and topics; DIR/logs/<node>.log links to its container's log). Without it every node is its own process.
# Writes DIR/logs/<node>.log, DIR/params/, DIR/pids.tsv, DIR/metrics.json,
# DIR/ground_truth.npz, the bag DIR/bag/ and its report DIR/report/, and prints a summary.
# Stops every child with SIGINT at the end, on Ctrl-C or on SIGTERM and waits for it; exits
# non-zero if any node failed (a shell started with SIGINT ignored, e.g. by nohup or as a
# background job of a script, cannot trap it: send SIGTERM). ROS_DOMAIN_ID comes from the
# environment (default 0).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,35p' "$0" | sed 's/^# \{0,1\}//'; }

scenario="circle"; duration=""; noise=""; out=""; seed=0; tuner="on"; artifact=""; record="on"
fault_args=(); handover="on"; network="off"; respawn="off"; transport="udp"; namespace=""; base="sim"; containers=""

while [[ $# -gt 0 ]]; do
    case "$1" in
        --scenario) scenario="${2:?--scenario needs a value}"; shift 2 ;;
        --duration) duration="${2:?--duration needs a value}"; shift 2 ;;
        --noise) noise="${2:?--noise needs on or off}"; shift 2 ;;
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        --seed) seed="${2:?--seed needs a number}"; shift 2 ;;
        --tuner) tuner="${2:?--tuner needs on, fixed or off}"; shift 2 ;;
        --artifact) artifact="${2:?--artifact needs a file}"; shift 2 ;;
        --record) record="${2:?--record needs on or off}"; shift 2 ;;
        --loss|--delay|--jitter|--reorder) fault_args+=("$1" "${2:?$1 needs a value}"); shift 2 ;;
        --handover) handover="${2:?--handover needs on or off}"; shift 2 ;;
        --network) network="${2:?--network needs on or off}"; shift 2 ;;
        --respawn) respawn="${2:?--respawn needs on or off}"; shift 2 ;;
        --transport) transport="${2:?--transport needs udp or shm}"; shift 2 ;;
        --namespace) namespace="${2:?--namespace needs a name}"; shift 2 ;;
        --base) base="${2:?--base needs sim or external}"; shift 2 ;;
        --containers) containers="${2:?--containers needs a number}"; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "run_formation: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
    esac
done
[[ -z "$noise" || "$noise" == on || "$noise" == off ]] || { echo "run_formation: --noise must be on or off" >&2; exit 2; }
[[ "$record" == on || "$record" == off ]] || { echo "run_formation: --record must be on or off" >&2; exit 2; }
[[ "$network" == on || "$network" == off ]] || { echo "run_formation: --network must be on or off" >&2; exit 2; }
[[ "$respawn" == on || "$respawn" == off ]] || { echo "run_formation: --respawn must be on or off" >&2; exit 2; }
[[ -z "$containers" || "$containers" =~ ^[1-9][0-9]*$ ]] || { echo "run_formation: --containers must be a whole number >= 1, got '$containers'" >&2; exit 2; }
[[ "$base" == sim || "$base" == external ]] || { echo "run_formation: --base must be sim or external" >&2; exit 2; }
[[ "$transport" == shm || "$transport" == udp ]] || { echo "run_formation: --transport must be udp or shm" >&2; exit 2; }
[[ -z "$namespace" || "$namespace" =~ ^[A-Za-z][A-Za-z0-9_]*$ ]] || { echo "run_formation: --namespace must be a ROS name (a letter, then letters, digits or _), got '$namespace'" >&2; exit 2; }
ns_prefix="${namespace:+/$namespace}"
ns_args=()
[[ -n "$namespace" ]] && ns_args=(-r "__ns:=$ns_prefix" -r "/diagnostics:=$ns_prefix/diagnostics")
out="${out:-$ROOT/runs/$(date +%Y%m%d-%H%M%S)-$scenario}"
if [[ "$record" == on && -n "$(ls -A "$out/bag" 2>/dev/null)" ]]; then
    echo "run_formation: $out/bag already holds a bag; choose another --out" >&2; exit 2
fi

if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"
# Fast DDS transport and discovery (formation_broadcast/transport.py): UDP on the loopback by
# default; discovery stays on this host unless --network on. Anyone who can reach the DDS domain
# can publish a fake leader pose. Both profiles make a restarted node found again within about
# a second (more initial announcements), not after the 3 s periodic one.
transport_env="$(python -m formation_broadcast.transport --transport "$transport" --network "$network")"
eval "$transport_env"

mkdir -p "$out/logs"; : > "$out/pids.tsv"; : > "$out/exits.tsv"
plan_args=(plan --scenario "$scenario" --out "$out" --seed "$seed" --tuner "$tuner"
           --artifact "$artifact" --record "$record" --handover "$handover" --base "$base" ${fault_args[@]+"${fault_args[@]}"})
[[ -n "$duration" ]] && plan_args+=(--duration "$duration")
[[ -n "$noise" ]] && plan_args+=(--noise "$noise")
run_seconds="$(python -m formation_broadcast.run_tools "${plan_args[@]}")"
python -m formation_broadcast.run_tools pack --out "$out" --containers "${containers:-0}" \
    --respawn "$respawn"

# `ros2 run PKG EXE` where ros2 exists; otherwise the same installed executable it would run.
# Nodes named in OMNI_NETNS_NODES run in network namespace OMNI_NETNS (scripts/netns_formation.sh).
# A restart's spare (launch --spare) runs omni_robot's standby directly, whose pid is the node's.
start_node() {
    local pkg="$1" exe="$2"; shift 2
    if [[ "${mode:-node}" == spare ]]; then
        exec "${netns_prefix[@]}" "$ROOT/ros_ws/install/omni_robot/lib/omni_robot/standby" \
            "$pkg" "$exe" "$@"
    elif type -P ros2 >/dev/null 2>&1; then  # a real ros2, not env.sh's function
        exec "${netns_prefix[@]}" ros2 run "$pkg" "$exe" "$@"
    else
        exec "${netns_prefix[@]}" "$ROOT/ros_ws/install/$pkg/lib/$pkg/$exe" "$@"
    fi
}

# Job control: background nodes get their own process group and do not ignore SIGINT
# (non-interactive bash starts background jobs with SIGINT ignored).
set -m
pids=(); names=(); packages=(); executables=(); param_files=(); spare_pids=()
stop_all() {
    local pid
    for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
    for pid in "${spare_pids[@]}"; do [[ -z "$pid" ]] || kill -TERM "$pid" 2>/dev/null || true; done
}
on_signal() { echo "[run] interrupted: stopping nodes"; interrupted=1; }
interrupted=0
trap on_signal INT TERM

echo "[run] scenario $scenario for $run_seconds s, ROS_DOMAIN_ID=$ROS_DOMAIN_ID" \
     "(discovery $ROS_AUTOMATIC_DISCOVERY_RANGE), output $out"
# Before the trajectory's clock can start, the observers must hear every robot: DDS matching
# of a new publisher can take seconds on a loaded machine (bounded wait on their logs).
wait_until_observed() {
    local robot log
    for _ in $(seq 300); do
        local missing=0
        for robot in $(awk -F'\t' '$3 == "robot" {print $1}' "$out/nodes.tsv"); do
            for log in recorder formation_monitor; do
                [[ -f "$out/logs/$log.log" ]] || continue
                grep -q "first message on $ns_prefix/$robot/ground_truth" "$out/logs/$log.log" || missing=1
            done
        done
        [[ $missing -eq 0 || $interrupted -ne 0 ]] && return 0
        sleep 0.1
    done
    echo "[run] warning: observers did not hear every robot within 30 s" >&2
}

# Start node $1 (package $2, executable $3, parameter file $4, extra ROS arguments after);
# its output is appended to DIR/logs/<node>.log and its pid to DIR/pids.tsv. With --spare
# first, a spare of it instead (omni_robot.standby: imported, waiting for SIGUSR2), not in
# pids.tsv until it takes over (promote_spare).
launch() {
    local mode=node
    if [[ "$1" == --spare ]]; then mode=spare; shift; fi
    local node="$1" pkg="$2" exe="$3" params="$4"; shift 4
    netns_prefix=(env)
    if [[ -n "${OMNI_NETNS:-}" && " ${OMNI_NETNS_NODES:-} " == *" $node "* ]]; then
        netns_prefix=(ip netns exec "$OMNI_NETNS")
    fi
    if [[ "$exe" == container ]]; then
        start_node "$pkg" "$exe" --table "$params" --ros-args ${ns_args[@]+"${ns_args[@]}"} "$@" \
            >> "$out/logs/$node.log" 2>&1 &
    else
        start_node "$pkg" "$exe" --ros-args -r "__node:=$node" ${ns_args[@]+"${ns_args[@]}"} \
            --params-file "$params" "$@" \
            >> "$out/logs/$node.log" 2>&1 &
    fi
    [[ "$mode" == node ]] && record_pid "$node" $!
    return 0
}

# pids.tsv names every node with the process that runs it (process $1, pid $2; a container
# runs several).
record_pid() {
    local member
    for member in $(awk -F'\t' -v p="$1" '$2 == p {print $1}' "$out/members.tsv"); do
        printf '%s\t%s\n' "$member" "$2" >> "$out/pids.tsv"
        [[ "$member" == "$1" ]] || ln -sf "$1.log" "$out/logs/$member.log"
    done
}

# Reap process $1 of node $2 into $reaped_status and append it to DIR/exits.tsv (not in a
# subshell: only this shell can wait for its children).
reap() {
    reaped_status=0
    wait "$1" || reaped_status=$?
    printf '%s\t%s\t%s\n' "$2" "$1" "$reaped_status" >> "$out/exits.tsv"
}

# Whether table $1 (a container's) holds a node of an executable matching regex $2.
table_has() { awk -F'\t' -v e="^($2)\$" '$3 ~ e {found = 1} END {exit !found}' "$1"; }

# Whether process $1 (executable $2, parameter file or table $3) is restarted when it dies: a
# container only if no node in it is one that is never restarted (run_tools.NEVER_RESPAWNED).
restartable() {
    [[ "$respawnable" == *" $2 "* ]] || return 1
    [[ "$2" != container ]] || ! table_has "$3" 'robot|base_sim|formation_monitor|recorder'
}

# The clock time (s) of the trajectory's t = 0 that log $1 names, or nothing yet.
trajectory_origin() {
    grep -o 'trajectory clock started at [0-9.]*' "$1" 2>/dev/null | head -1 | awk '{print $5}'
}

# A respawned trajectory generator keeps the original clock (its log says when it started),
# in a container too (only that node declares time_origin).
respawn_args() {
    local origin
    if [[ "$1" == leader_trajectory ]] || { [[ "$1" == container ]] && table_has "$3" leader_trajectory; }; then
        origin="$(trajectory_origin "$out/logs/$2.log")" || true
        [[ -n "$origin" ]] && echo "-p time_origin:=$origin"
    fi
}

# --respawn on keeps a spare of every process it restarts (omni_robot.standby): a restart then
# costs the node's construction and discovery, not Python's start-up (about 0.15 s instead of
# 0.65 s on an idle machine, 0.26 against 1.1 s on a busy one). Spares start once the
# trajectory's clock is known (the restarted generator must keep it), one every 0.5 s, and a
# new one 2 s after a spare took over, so that it does not slow the one that did.
spare_due=(); next_spare_ns=0
keep_spares() {
    local i now
    now=$(date +%s%N)
    (( now >= next_spare_ns )) || return 0
    for i in "${!pids[@]}"; do
        [[ -n "${can_restart[$i]}" && $now -ge ${spare_due[$i]:-0} ]] || continue
        if [[ -n "${spare_pids[$i]:-}" ]]; then
            kill -0 "${spare_pids[$i]}" 2>/dev/null && continue
            wait "${spare_pids[$i]}" 2>/dev/null || true  # a spare that died unused
        fi
        # shellcheck disable=SC2046
        launch --spare "${names[$i]}" "${packages[$i]}" "${executables[$i]}" "${param_files[$i]}" \
            $(respawn_args "${executables[$i]}" "${names[$i]}" "${param_files[$i]}")
        spare_pids[$i]=$!
        next_spare_ns=$(( now + 500000000 ))
        return 0
    done
}

# Hand process $1's place to its spare if that one is alive and ready; false otherwise.
promote_spare() {
    local i="$1" spare="${spare_pids[$1]:-}"
    [[ -n "$spare" ]] && kill -0 "$spare" 2>/dev/null &&
        grep -q "standby ready (pid $spare)" "$out/logs/${names[$i]}.log" || return 1
    kill -USR2 "$spare"
    pids[$i]=$spare; spare_pids[$i]=""
    record_pid "${names[$i]}" "$spare"
    spare_due[$i]=$(( $(date +%s%N) + 2000000000 ))
}

while IFS=$'\t' read -r node pkg exe params; do
    [[ "$exe" == leader_trajectory ]] && wait_until_observed
    : > "$out/logs/$node.log"
    launch "$node" "$pkg" "$exe" "$params"
    pids+=($!); names+=("$node"); packages+=("$pkg"); executables+=("$exe")
    param_files+=("$params")
    if [[ "$node" == recorder || "$node" == formation_monitor ]] ||
       grep -q "^formation_monitor"$'\t'"$node\$" "$out/members.tsv"; then
        # Start the others once the observers have subscribed (bounded wait on the log).
        for _ in $(seq 100); do
            grep -q '; ready' "$out/logs/$node.log" 2>/dev/null && break
            kill -0 "$!" 2>/dev/null || break
            sleep 0.1
        done
    fi
done < "$out/processes.tsv"

# The run time counts from the trajectory's t = 0 (it waits for its subscribers, and t = 0
# falls start_delay later: the time its log names): wait for that line, bounded, then for the
# run time or a signal. A node that dies early is reported; the others run on (the formation
# must survive it) and the run exits non-zero.
origin=""
for _ in $(seq 300); do
    origin="$(trajectory_origin "$out/logs/leader_trajectory.log")" || true
    [[ -n "$origin" || $interrupted -ne 0 ]] && break
    sleep 0.1
done
start_ns=$(date +%s%N)
if [[ -n "$origin" ]]; then
    start_ns=$(awk -v o="$origin" -v n="$start_ns" 'BEGIN {o *= 1e9; printf "%.0f", (o > n ? o : n)}')
fi
deadline=$(( start_ns + ${run_seconds%.*} * 1000000000 + 500000000 ))
declare -A reported=()
respawnable=" formation_follower tuner leader_trajectory fault_relay container "
can_restart=()
for i in "${!pids[@]}"; do
    can_restart[$i]=""
    if [[ "$respawn" == on ]] && restartable "${names[$i]}" "${executables[$i]}" "${param_files[$i]}"; then
        can_restart[$i]=1
    fi
done
while [[ $interrupted -eq 0 && $(date +%s%N) -lt $deadline ]]; do
    for i in "${!pids[@]}"; do
        if [[ -z "${reported[$i]:-}" ]] && ! kill -0 "${pids[$i]}" 2>/dev/null; then
            if [[ -n "${can_restart[$i]}" ]]; then
                reap "${pids[$i]}" "${names[$i]}"
                if promote_spare "$i"; then
                    echo "[run] node ${names[$i]} exited (status $reaped_status): its spare" \
                         "(pid ${pids[$i]}) took over" >&2
                    continue
                fi
                echo "[run] node ${names[$i]} exited (status $reaped_status): restarting" >&2
                # shellcheck disable=SC2046
                launch "${names[$i]}" "${packages[$i]}" "${executables[$i]}" "${param_files[$i]}" \
                    $(respawn_args "${executables[$i]}" "${names[$i]}" "${param_files[$i]}")
                pids[$i]=$!
            else
                echo "[run] node ${names[$i]} exited early" >&2; reported[$i]=1
            fi
        fi
    done
    [[ "$respawn" == off ]] || keep_spares
    sleep 0.2
done

stop_all
failed=()
for i in "${!pids[@]}"; do
    # A node that ignores SIGINT for 10 s is killed and counts as failed; SIGUSR1 first makes
    # it write every thread's traceback to its log (faulthandler, omni_robot.node_runner).
    for _ in $(seq 100); do kill -0 "${pids[$i]}" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "${pids[$i]}" 2>/dev/null; then
        echo "[run] node ${names[$i]} ignored SIGINT for 10 s: killed (tracebacks in its log)" >&2
        kill -USR1 "${pids[$i]}" 2>/dev/null || true
        sleep 0.5
        kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
    reap "${pids[$i]}" "${names[$i]}"
    [[ $reaped_status -eq 0 ]] || failed+=("${names[$i]} (exit $reaped_status)")
done
for pid in "${spare_pids[@]}"; do  # unused spares end on SIGTERM with exit 0, not counted
    [[ -n "$pid" ]] || continue
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
done

if [[ -f "$out/metrics.json" ]]; then
    python -m formation_broadcast.run_tools summary "$out/metrics.json"
fi
if [[ -f "$out/bag/metadata.yaml" ]]; then
    "$ROOT/scripts/report.sh" "$out/bag" "$out/report" || failed+=("report")
fi
echo "[run] results in $out (metrics.json, logs/, bag/, report/summary.md)"
if [[ ${#failed[@]} -gt 0 ]]; then
    echo "[run] FAILED nodes: ${failed[*]} (see $out/logs/)" >&2
    exit 1
fi
[[ $interrupted -eq 0 ]] || exit 1
