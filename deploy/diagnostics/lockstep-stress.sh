#!/usr/bin/env bash
# Runs the lock-step closed loop for hours under CPU load, to meet on purpose the rare stall of the
# reliable command stream (safety -> simulator over UDP loopback: the simulator's received-command
# count freezes while the safety service goes on writing; docs/decisions/0005-stream-watchdog.md,
# docs/deployment.md "Real time on one host", issue 28 item 3).
#
#   sudo deploy/diagnostics/lockstep-stress.sh --hours H [--load N] [--out DIR] [--domain D] [--build build]
#        [--episodes 50] [--steps 300] [--home-every 5] [--chunk-timeout S] [--load-nice V]
#        [--sniff-window 60] [--sniff-keep 5] [--no-sniff] [--summary-every 300] [--max-captures 10]
#        [--inject-deaf N] [--dds-profiles FILE]
#
# What runs (as tests/integration/safety_closed_loop_test.cpp's start_loop, every participant
# airhockey.participant.udp of configs/dds/profiles.xml):
#   airhockey-simulator   lock-step, nominal profile, camera off (OUT/sim.yaml, the test's file)
#   airhockey-safety      configs/safety/safety.yaml
#   airhockey-test-agent  configs/safety/test_agent.yaml
#   airhockey-safety-client --scenario campaign --episodes E --steps S --home-every H, one chunk
#                         after the other until the hours are spent (the last chunk is cut then)
#   N busy loops (sh -c 'while :; do :; done', nice V) beside them; default 2, on a 2-core host
#   rtps-sniff.py on lo (all user writers, only this domain's ports) in consecutive windows of
#                         --sniff-window s into OUT/sniff/, the last --sniff-keep kept
# on a DDS domain of 210..230 by default (the first without sockets, locked by
# /tmp/airhockey_stress_domain_<D>.lock; the test suite reserves 1..200).
#
# What counts as a stall (each one gets OUT/stall-<n>/ while --max-captures allows; the events
# are in OUT/events.txt):
#   watchdog  the simulator logs "the command reader is re-created (stall X, ...)" with a new X
#   frozen    two status lines of the simulator (every 10 s) with the same accepted-command count
#             (in lock-step the safety service commands every period, idle too); told apart by
#             the status line's lock_step_late ("dup D/L"): "late" (commands arrive but are
#             dropped as a period late, the watchdog sees samples and says nothing) or "silent"
#   failed    a chunk that exits non-zero (an episode that did not reach its steps, a homing
#             that did not reach home, readers that did not match)
#   hung      a chunk that runs past --chunk-timeout (default: 3 x the median wall time of the
#             completed chunks; before the first one, 3 x an estimate from E, S and H): captured,
#             then SIGTERM (it prints its RESULT), the next chunk started
# Two failed/hung chunks in a row, or a service that exits, restart the three services (a new
# "generation": logs OUT/logs/<name>.<gen>.log).
# OUT/stall-<n>/: reason.txt, the services' log tails, the chunk's log, `ss -uamp` of the whole
# host and of this run's processes (skmem d = socket drops), /proc/net/snmp's Udp lines, the
# sniff windows around it (the ones kept, the one being written, and the next one; gzipped once
# complete), and the same tails and ss taken again when the next window starts (*-after.*).
#
# OUT/summary.txt is written every --summary-every s and at exit. Exit status: 0 no stall (of
# any kind above), 1 a stall, 2 a usage or start-up error or a service that exited (no stall).
# On any exit every process this script started is stopped (TERM, then KILL after 10 s).
# --inject-deaf N passes --test-deaf-commands-after N to the simulator (its fault injection: the
# command reader deaf after N commands until the watchdog re-creates it): a check that the
# stall is seen and captured, not a measurement.
set -u -o pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
ORIG_ARGS=("$@")
HOURS="" LOAD=2 LOAD_NICE=0 OUT="" DOMAIN="" BUILD=build
EPISODES=50 STEPS=300 HOME_EVERY=5 CHUNK_TIMEOUT="" SNIFF=1 SNIFF_WINDOW=60 SNIFF_KEEP=5
SUMMARY_EVERY=300 MAX_CAPTURES=10 INJECT_DEAF="" PARTICIPANT=airhockey.participant.udp

usage() { sed -n '2,/^set -u/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }
die() { echo "lockstep-stress: $*" >&2; exit 2; }
num() { [[ $2 =~ ^[0-9]+$ ]] || die "$1 wants a whole number, not '$2'"; }

while (($#)); do
  case $1 in
    --hours) HOURS=${2:-}; shift 2 ;;
    --load) LOAD=${2:-}; num --load "$LOAD"; shift 2 ;;
    --load-nice) LOAD_NICE=${2:-}; [[ $LOAD_NICE =~ ^-?[0-9]+$ ]] || die "--load-nice wants -20..19"; shift 2 ;;
    --out) OUT=${2:-}; shift 2 ;;
    --domain) DOMAIN=${2:-}; num --domain "$DOMAIN"; shift 2 ;;
    --build) BUILD=${2:-}; shift 2 ;;
    --dds-profiles) PROFILES_ARG=${2:-}; shift 2 ;;
    --episodes) EPISODES=${2:-}; num --episodes "$EPISODES"; shift 2 ;;
    --steps) STEPS=${2:-}; num --steps "$STEPS"; shift 2 ;;
    --home-every) HOME_EVERY=${2:-}; num --home-every "$HOME_EVERY"; shift 2 ;;
    --chunk-timeout) CHUNK_TIMEOUT=${2:-}; num --chunk-timeout "$CHUNK_TIMEOUT"; shift 2 ;;
    --sniff-window) SNIFF_WINDOW=${2:-}; num --sniff-window "$SNIFF_WINDOW"; shift 2 ;;
    --sniff-keep) SNIFF_KEEP=${2:-}; num --sniff-keep "$SNIFF_KEEP"; shift 2 ;;
    --no-sniff) SNIFF=0; shift ;;
    --summary-every) SUMMARY_EVERY=${2:-}; num --summary-every "$SUMMARY_EVERY"; shift 2 ;;
    --max-captures) MAX_CAPTURES=${2:-}; num --max-captures "$MAX_CAPTURES"; shift 2 ;;
    --inject-deaf) INJECT_DEAF=${2:-}; num --inject-deaf "$INJECT_DEAF"; shift 2 ;;
    -h|--help) usage 0 ;;
    *) echo "lockstep-stress: unknown argument '$1'" >&2; usage 2 ;;
  esac
done
[[ $HOURS =~ ^[0-9]*\.?[0-9]+$ ]] || die "--hours H is required (a positive number, e.g. 10 or 0.03)"
RUN_S=$(awk -v h="$HOURS" 'BEGIN { printf "%d", h * 3600 }')
((RUN_S > 0)) || die "--hours $HOURS is less than a second"
((EPISODES > 0 && STEPS > 0)) || die "--episodes and --steps must be positive"
((SNIFF_WINDOW >= 5 && SNIFF_KEEP >= 2)) || die "--sniff-window is at least 5 s, --sniff-keep at least 2"
[[ $BUILD = /* ]] || BUILD=$ROOT/$BUILD
BIN=$BUILD/bin
for b in airhockey-simulator airhockey-safety airhockey-test-agent airhockey-safety-client; do
  [[ -x $BIN/$b ]] || die "$BIN/$b is missing (build it: cmake --build $BUILD)"
done
PROFILES=${PROFILES_ARG:-$ROOT/configs/dds/profiles.xml}  # the services' default too (their source dir's)
SNIFFER=$ROOT/deploy/diagnostics/rtps-sniff.py
if ((SNIFF)); then
  (($(id -u) == 0)) || die "rtps-sniff.py needs root (an AF_PACKET socket); run with sudo, or pass --no-sniff"
  [[ -r $SNIFFER ]] || die "$SNIFFER is missing"
  command -v python3 >/dev/null || die "python3 is missing (rtps-sniff.py)"
fi

# ---- the domain: outside the test suite's 1..200, no sockets on its ports, locked while we run
domain_ports_in_use() {  # how many UDP sockets are bound to a port of domain $1
  local lo=$((7400 + 250 * $1))
  ss -uanH 2>/dev/null | awk -v lo="$lo" -v hi=$((lo + 249)) '{ n = split($4, a, ":"); p = a[n] + 0; if (p >= lo && p <= hi) c++ } END { print c + 0 }'
}
take_domain() {  # locks domain $1 on fd 9; fails if it is locked or in use
  exec 9>"/tmp/airhockey_stress_domain_$1.lock" || return 1
  flock -n 9 || { exec 9>&-; return 1; }
  (($(domain_ports_in_use "$1") == 0)) || { exec 9>&-; return 1; }
}
if [[ -n $DOMAIN ]]; then
  ((DOMAIN <= 232)) || die "--domain $DOMAIN: DDS domains are 0..232"
  ((DOMAIN < 1 || DOMAIN > 200)) || die "--domain $DOMAIN: 1..200 are the test suite's (tests/support/test_env.hpp); take 201..232"
  take_domain "$DOMAIN" || die "domain $DOMAIN is locked by another stress run or has sockets on its ports"
else
  for d in $(seq 210 230); do take_domain "$d" && { DOMAIN=$d; break; }; done
  [[ -n $DOMAIN ]] || die "no free domain in 210..230"
fi
PORT_LO=$((7400 + 250 * DOMAIN)) PORT_HI=$((7400 + 250 * DOMAIN + 249))

[[ -n $OUT ]] || OUT=/tmp/lockstep-stress-$(date +%Y%m%d-%H%M%S)
mkdir -p "$OUT/logs" "$OUT/chunks" "$OUT/sniff" || die "cannot make $OUT"
OUT=$(cd "$OUT" && pwd)
EVENTS=$OUT/events.txt
CHUNKS_TSV=$OUT/chunks.tsv
printf 'chunk\tgen\tstart\twall_s\trc\tend\tepisodes\thomes\thomes_ok\n' >"$CHUNKS_TSV"
: >"$EVENTS"
SIM_CONFIG=$OUT/sim.yaml
cat >"$SIM_CONFIG" <<EOF
profile: nominal
config_dir: $ROOT/configs/sim
clock:
  mode: lock_step
  lock_step_timeout_s: 0.2
  lock_step_on_timeout: advance
camera:
  enabled: false
EOF

now() { date +%s; }
stamp() { date '+%Y-%m-%dT%H:%M:%S'; }
say() { echo "$(stamp) $*"; }
event() { echo "$(stamp) $*" >>"$EVENTS"; say "$*"; }
quote() { printf '%q ' "$@"; }

DDS_ARGS=(--domain "$DOMAIN" --dds-profiles "$PROFILES" --dds-participant "$PARTICIPANT")
SIM_CMD=("$BIN/airhockey-simulator" --config "$SIM_CONFIG" "${DDS_ARGS[@]}")
[[ -n $INJECT_DEAF ]] && SIM_CMD+=(--test-deaf-commands-after "$INJECT_DEAF")
SAFETY_CMD=("$BIN/airhockey-safety" --config "$ROOT/configs/safety/safety.yaml" "${DDS_ARGS[@]}")
AGENT_CMD=("$BIN/airhockey-test-agent" --config "$ROOT/configs/safety/test_agent.yaml" "${DDS_ARGS[@]}")
CLIENT_CMD=("$BIN/airhockey-safety-client" --scenario campaign "${DDS_ARGS[@]}"
            --episodes "$EPISODES" --steps "$STEPS" --home-every "$HOME_EVERY")
LOAD_CMD=(nice -n "$LOAD_NICE" sh -c 'while :; do :; done')
SNIFF_CMD=(python3 "$SNIFFER" "$SNIFF_WINDOW" --iface lo --all-writers)

# ---- state
START=$(now) END=$(($(now) + RUN_S)) NEXT_SUMMARY=$(($(now) + SUMMARY_EVERY))
GEN=0 SIM_PID="" SAFETY_PID="" AGENT_PID="" SNIFF_PGID="" LOAD_PIDS=()
CLIENT_PID="" CHUNK=0 CHUNK_START=0 CHUNK_LIMIT=0 CHUNK_LOG="" CONSECUTIVE_FAILS=0 START_FAILED=0
CHUNKS_OK=0 CHUNKS_FAILED=0 CHUNKS_HUNG=0 CHUNKS_CUT=0 CHUNK_DURATIONS=()
EPISODES_DONE=0 HOMES=0 HOMES_OK=0 COMMANDS_CHECKED=0
WD_STALLS=0 WD_RECOVERY_LINES=0 WD_GEN_STALLS=0 WD_GEN_STATUS=0 WD_BACK=0
SUSPECT_FAILED=0 SUSPECT_HUNG=0 SUSPECT_FROZEN=0 SERVICE_EXITS=0
SIM_OFFSET=0 LAST_CMD="" FROZEN=0 SIM_CMDS_DONE=0 SIM_CMDS_GEN=0 SIM_TIMEOUTS_DONE=0 SIM_TIMEOUTS_GEN=0
SIM_LATE_DONE=0 SIM_LATE_GEN=0 LAST_LATE=0 LAST_TO=0 FROZEN_LATE=0 FROZEN_SILENT=0
LAST_STATUS="" CAPTURES=0 CAPTURE_DIRS=() PENDING=() LAST_WD_DIR="" FINISHED=0 STOPPING=0

log_of() { echo "$OUT/logs/$1.$GEN.log"; }

# ---- the sniffer: consecutive windows OUT/sniff/win-NNNNN.txt, the newest --sniff-keep kept;
# OUT/sniff/current holds the index of the window being written. Its own process group.
sniff_loop() {
  trap - EXIT INT TERM HUP
  local k=0 f
  while :; do
    k=$((k + 1))
    f=$(printf '%s/sniff/win-%05d.txt' "$OUT" "$k")
    echo "# window $k from $(stamp), ${SNIFF_WINDOW} s, lo, ports $PORT_LO..$PORT_HI (domain $DOMAIN)" >"$f"
    echo "$k" >"$OUT/sniff/current"
    "${SNIFF_CMD[@]}" 2>>"$OUT/sniff/sniff.err" |
      awk -v lo="$PORT_LO" -v hi="$PORT_HI" '{ n = split($3, a, ":"); p = a[n] + 0; if (p >= lo && p <= hi) print }' >>"$f"
    rm -f "$(printf '%s/sniff/win-%05d.txt' "$OUT" $((k - SNIFF_KEEP + 1)))"
    [[ -s $OUT/sniff/sniff.err ]] && grep -q 'Error\|Traceback' "$OUT/sniff/sniff.err" && sleep 1  # no busy loop if it fails
  done
}
sniff_current() { cat "$OUT/sniff/current" 2>/dev/null || echo 0; }

start_sniff() {
  ((SNIFF)) || return 0
  set -m  # a process group of its own: the loop, python and awk stop together
  sniff_loop &
  SNIFF_PGID=$!
  set +m
  say "sniffing lo (domain $DOMAIN ports $PORT_LO..$PORT_HI) in windows of $SNIFF_WINDOW s, pgid $SNIFF_PGID"
}

start_load() {
  local i
  for ((i = 0; i < LOAD; i++)); do
    "${LOAD_CMD[@]}" &
    LOAD_PIDS+=($!)
  done
  ((LOAD)) && say "load: $LOAD busy loops (nice $LOAD_NICE), pids ${LOAD_PIDS[*]}"
}

# ---- the three services (one generation)
start_services() {
  GEN=$((GEN + 1))
  SIM_OFFSET=0 LAST_CMD="" FROZEN=0 WD_GEN_STALLS=0 WD_GEN_STATUS=0 SIM_CMDS_GEN=0 SIM_TIMEOUTS_GEN=0
  SIM_LATE_GEN=0 LAST_LATE=0 LAST_TO=0
  "${SIM_CMD[@]}" >"$(log_of sim)" 2>&1 & SIM_PID=$!
  "${SAFETY_CMD[@]}" >"$(log_of safety)" 2>&1 & SAFETY_PID=$!
  "${AGENT_CMD[@]}" >"$(log_of agent)" 2>&1 & AGENT_PID=$!
  say "generation $GEN: simulator $SIM_PID, safety $SAFETY_PID, test agent $AGENT_PID"
  local t=0
  until grep -q '^READY' "$(log_of safety)" 2>/dev/null; do
    ((t++ < 300)) || { event "generation $GEN: the safety service was not READY within 30 s"; return 1; }
    kill -0 "$SAFETY_PID" 2>/dev/null || { event "generation $GEN: the safety service exited at start"; return 1; }
    sleep 0.1
  done
}

stop_pid() {  # TERM, then KILL after $2 s (default 10); returns the exit status
  local pid=$1 t=0 limit=$((${2:-10} * 10))
  [[ -n $pid ]] || return 0
  kill -TERM "$pid" 2>/dev/null
  while kill -0 "$pid" 2>/dev/null && ((t++ < limit)); do sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
}

stop_services() {
  local p stopping=$STOPPING
  STOPPING=1  # no "frozen" from the last lines
  for p in "$AGENT_PID" "$SAFETY_PID" "$SIM_PID"; do stop_pid "$p"; done
  poll_sim_log  # the last lines
  STOPPING=$stopping
  SIM_CMDS_DONE=$((SIM_CMDS_DONE + SIM_CMDS_GEN)) SIM_TIMEOUTS_DONE=$((SIM_TIMEOUTS_DONE + SIM_TIMEOUTS_GEN))
  SIM_LATE_DONE=$((SIM_LATE_DONE + SIM_LATE_GEN))
  SIM_CMDS_GEN=0 SIM_TIMEOUTS_GEN=0 SIM_LATE_GEN=0
  SIM_PID="" SAFETY_PID="" AGENT_PID=""
}

# ---- snapshots
our_pids() { echo "$SIM_PID $SAFETY_PID $AGENT_PID $CLIENT_PID"; }
ss_ours() {  # ss -uamp lines (socket and its skmem line) of our processes
  ss -uamp 2>/dev/null | awk -v pids=" $(our_pids) " '
    keep { print; keep = 0; next }
    match($0, /pid=[0-9]+/) { p = substr($0, RSTART + 4, RLENGTH - 4); if (index(pids, " " p " ")) { print; keep = 1 } }'
}
drops_of() {  # the socket drops (skmem d) of pid $1, summed over its sockets
  ss -uamp 2>/dev/null | awk -v pid="$1" '
    keep { if (match($0, /,d[0-9]+/)) s += substr($0, RSTART + 2, RLENGTH - 2); keep = 0; next }
    index($0, "pid=" pid ",") { keep = 1 } END { print s + 0 }'
}
snapshot() {  # $1: folder, $2: file suffix ("" or "-after"), $3: the chunk's log
  local d=$1 s=$2 chunk_log=${3:-}
  tail -n 300 "$(log_of sim)" >"$d/sim$s.tail" 2>/dev/null
  tail -n 200 "$(log_of safety)" >"$d/safety$s.tail" 2>/dev/null
  tail -n 100 "$(log_of agent)" >"$d/agent$s.tail" 2>/dev/null
  [[ -n $chunk_log ]] && cp "$chunk_log" "$d/chunk$s.log" 2>/dev/null
  {
    echo "# $(stamp): simulator $SIM_PID, safety $SAFETY_PID, test agent $AGENT_PID, client ${CLIENT_PID:--}"
    ss_ours
    echo
    echo "# the whole host: ss -uamp"
    ss -uamp 2>/dev/null
  } >"$d/ss-uamp$s.txt"
  grep '^Udp' /proc/net/snmp >"$d/snmp$s.txt" 2>/dev/null
}

capture() {  # $1: kind (watchdog, frozen, failed, hung, exit), $2: the detail
  local kind=$1 detail=$2 n d f
  CAPTURES=$((CAPTURES + 1))
  n=$CAPTURES
  if ((n > MAX_CAPTURES)); then
    event "$kind: $detail (not captured: --max-captures $MAX_CAPTURES reached)"
    return 0
  fi
  if [[ $kind == exit ]]; then d=$OUT/exit-$n; else d=$OUT/stall-$n; fi
  mkdir -p "$d"
  {
    echo "time: $(stamp)"
    echo "kind: $kind"
    echo "detail: $detail"
    echo "generation: $GEN, chunk: $CHUNK (started $((($(now) - CHUNK_START))) s ago), run time $(($(now) - START)) s"
    echo "simulator's last status line: $LAST_STATUS"
    ((SNIFF)) && echo "sniff window being written: $(sniff_current)"
  } >"$d/reason.txt"
  snapshot "$d" "" "$CHUNK_LOG"
  if ((SNIFF)); then
    for f in "$OUT"/sniff/win-*.txt; do [[ -e $f ]] && ln -f "$f" "$d/" 2>/dev/null; done
  fi
  # When the next window starts (without the sniffer: a window's time later), the same again.
  if ((SNIFF)); then PENDING+=("$d|$(($(sniff_current) + 1))|$CHUNK_LOG"); else PENDING+=("$d|$(($(now) + SNIFF_WINDOW))|$CHUNK_LOG"); fi
  CAPTURE_DIRS+=("${d#"$OUT"/}")
  [[ $kind == watchdog ]] && LAST_WD_DIR=$d
  event "$kind: $detail -> ${d#"$OUT"/}"
}

poll_pending() {  # $1: "all" at exit
  local keep=() p d need log f g cur
  cur=$(sniff_current)
  for p in ${PENDING[@]+"${PENDING[@]}"}; do
    IFS='|' read -r d need log <<<"$p"
    if ((SNIFF ? cur >= need : $(now) >= need)) || [[ ${1:-} == all ]]; then
      f=$(printf '%s/sniff/win-%05d.txt' "$OUT" "$need")
      [[ -e $f ]] && ln -f "$f" "$d/"
      snapshot "$d" "-after" "$log"
      # The windows before it are complete now: gzip them (up to ~50 MB a window raw).
      for g in "$d"/win-*.txt; do [[ -f $g && ${g##*/} != "${f##*/}" ]] && nice gzip -f -1 "$g"; done
    else
      keep+=("$p")
    fi
  done
  PENDING=(${keep[@]+"${keep[@]}"})
}

# ---- the simulator's log: watchdog lines and status lines
poll_sim_log() {
  local f size line x c text LC_ALL=C  # C: ${#text} counts bytes
  f=$(log_of sim)
  [[ -e $f ]] || return 0
  size=$(stat -c %s "$f")
  ((size > SIM_OFFSET)) || return 0
  text=$(tail -c +$((SIM_OFFSET + 1)) "$f" | head -c $((size - SIM_OFFSET)); echo x)
  text=${text%x}
  [[ $text == *$'\n'* ]] || return 0  # only whole lines; the rest next time
  text=${text%$'\n'*}$'\n'
  SIM_OFFSET=$((SIM_OFFSET + ${#text}))
  while IFS= read -r line; do
    if [[ $line == *"the command reader is re-created"* ]]; then
      WD_RECOVERY_LINES=$((WD_RECOVERY_LINES + 1))
      if [[ $line =~ \(stall\ ([0-9]+),\ recovery\ ([0-9]+)\) ]]; then x=${BASH_REMATCH[1]}; else x=$((WD_GEN_STALLS + 1)); fi
      if ((x > WD_GEN_STALLS)); then
        WD_STALLS=$((WD_STALLS + x - WD_GEN_STALLS)) WD_GEN_STALLS=$x
        capture watchdog "generation $GEN: ${line#*\] }"
      else
        echo "$(stamp) ${line}" >>"${LAST_WD_DIR:-$OUT}/reason.txt"
      fi
    elif [[ $line == *"arrive again after the stall"* ]]; then
      WD_BACK=$((WD_BACK + 1))
      event "watchdog: ${line#*\] }"
      [[ -n $LAST_WD_DIR ]] && echo "recovered: $line" >>"$LAST_WD_DIR/reason.txt"
    elif [[ $line == *" cmd stalls "* && $line =~ \ cmd\ ([0-9]+)\ ok ]]; then
      c=${BASH_REMATCH[1]}
      LAST_STATUS=${line#*\] }
      [[ $line =~ \ to\ ([0-9]+)\ pa10 ]] && SIM_TIMEOUTS_GEN=${BASH_REMATCH[1]}
      [[ $line =~ \ dup\ [0-9]+/([0-9]+)\  ]] && SIM_LATE_GEN=${BASH_REMATCH[1]}
      [[ $line =~ cmd\ stalls\ ([0-9]+) ]] && WD_GEN_STATUS=${BASH_REMATCH[1]}
      SIM_CMDS_GEN=$c
      if [[ -n $LAST_CMD && $c == "$LAST_CMD" ]] && ((!STOPPING)); then
        if ((!FROZEN)); then
          # Which kind: commands that arrive but are dropped as a period late (lock_step_late
          # grows), or none that arrive (the reader's stall, the watchdog's case).
          local late=$((SIM_LATE_GEN - LAST_LATE)) tmo=$((SIM_TIMEOUTS_GEN - LAST_TO)) how
          if ((late > 0)); then how="late: $late commands dropped as a period late"; FROZEN_LATE=$((FROZEN_LATE + 1))
          else how="silent: none dropped as late"; FROZEN_SILENT=$((FROZEN_SILENT + 1)); fi
          FROZEN=1 SUSPECT_FROZEN=$((SUSPECT_FROZEN + 1))
          capture frozen "generation $GEN: the simulator's accepted commands stay at $c over a status period ($how, $tmo lock-step timeouts)"
        fi
      else
        FROZEN=0
      fi
      LAST_CMD=$c LAST_LATE=$SIM_LATE_GEN LAST_TO=$SIM_TIMEOUTS_GEN
    fi
  done <<<"${text%$'\n'}"
}

# ---- chunks
expected_chunk_s() {  # the nominal wall time of a chunk
  if ((${#CHUNK_DURATIONS[@]})); then
    printf '%s\n' "${CHUNK_DURATIONS[@]}" | sort -n | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'
  else  # before the first: the episodes' stamp time in real time, 10 s a homing, 30 s to match
    echo $((EPISODES * STEPS / 50 + (HOME_EVERY > 0 ? EPISODES / HOME_EVERY : 0) * 10 + 30))
  fi
}
chunk_timeout() {
  if [[ -n $CHUNK_TIMEOUT ]]; then echo "$CHUNK_TIMEOUT"; else local e; e=$(expected_chunk_s); echo $((3 * e > 60 ? 3 * e : 60)); fi
}

start_chunk() {
  CHUNK=$((CHUNK + 1))
  CHUNK_LOG=$(printf '%s/chunks/chunk-%05d.log' "$OUT" "$CHUNK")
  CHUNK_START=$(now)
  CHUNK_LIMIT=$(chunk_timeout)
  "${CLIENT_CMD[@]}" >"$CHUNK_LOG" 2>&1 &
  CLIENT_PID=$!
}

end_chunk() {  # $1: rc, $2: how it ended (done, hung, cut, restart)
  local rc=$1 how=$2 wall res e=0 h=0 hok=0 cmds=0
  wall=$(($(now) - CHUNK_START))
  res=$(grep -m1 '^RESULT episodes=' "$CHUNK_LOG" 2>/dev/null)
  if [[ -n $res ]]; then
    [[ $res =~ episodes=([0-9]+) ]] && e=${BASH_REMATCH[1]}
    [[ $res =~ \ homes=([0-9]+) ]] && h=${BASH_REMATCH[1]}
    [[ $res =~ homes_ok=([0-9]+) ]] && hok=${BASH_REMATCH[1]}
    [[ $res =~ \ commands=([0-9]+) ]] && cmds=${BASH_REMATCH[1]}
  else  # killed before its RESULT: its homings
    h=$(grep -c '^HOME episode=' "$CHUNK_LOG" 2>/dev/null) hok=$(grep -c '^HOME .*reached=1' "$CHUNK_LOG" 2>/dev/null)
    e=$(grep '^HOME episode=' "$CHUNK_LOG" 2>/dev/null | tail -n1 | sed 's/HOME episode=\([0-9]*\).*/\1/')
    e=${e:-0}
  fi
  EPISODES_DONE=$((EPISODES_DONE + e)) HOMES=$((HOMES + h)) HOMES_OK=$((HOMES_OK + hok))
  COMMANDS_CHECKED=$((COMMANDS_CHECKED + cmds))
  case $how in
    done)
      if ((rc == 0)); then
        CHUNKS_OK=$((CHUNKS_OK + 1)) CONSECUTIVE_FAILS=0
        CHUNK_DURATIONS+=("$wall")
      else
        CHUNKS_FAILED=$((CHUNKS_FAILED + 1)) SUSPECT_FAILED=$((SUSPECT_FAILED + 1)) CONSECUTIVE_FAILS=$((CONSECUTIVE_FAILS + 1))
        how=failed
      fi ;;
    hung) CHUNKS_HUNG=$((CHUNKS_HUNG + 1)) CONSECUTIVE_FAILS=$((CONSECUTIVE_FAILS + 1)) ;;
    cut|restart) CHUNKS_CUT=$((CHUNKS_CUT + 1)) ;;
  esac
  printf '%d\t%d\t%s\t%d\t%d\t%s\t%d\t%d\t%d\n' "$CHUNK" "$GEN" "$(date -d "@$CHUNK_START" '+%Y-%m-%dT%H:%M:%S')" \
    "$wall" "$rc" "$how" "$e" "$h" "$hok" >>"$CHUNKS_TSV"
  say "chunk $CHUNK: $how rc $rc in $wall s: $e episodes, $h homings ($hok reached home)"
  if [[ $how == failed ]]; then
    capture failed "chunk $CHUNK exited $rc after $wall s: $(grep -v '^HOME\|^RESULT\|^largest\|^homing' "$CHUNK_LOG" | tail -n 3 | tr '\n' ' ')"
  fi
  CLIENT_PID=""
}

# ---- the summary
summary() {  # $1: "running" or "final"
  local f=$OUT/summary.txt stalls suspected drops_now="" p
  stalls=$((WD_STALLS))
  suspected=$((SUSPECT_FAILED + SUSPECT_HUNG + SUSPECT_FROZEN))
  if [[ -n $SIM_PID ]]; then
    drops_now="simulator $(drops_of "$SIM_PID"), safety $(drops_of "$SAFETY_PID"), test agent $(drops_of "$AGENT_PID") (generation $GEN, now)"
  fi
  {
    echo "lockstep-stress summary ($1, $(stamp))"
    echo "host: $(hostname), $(nproc) cores, $(uname -r); repository $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?')$(git -C "$ROOT" diff --quiet HEAD 2>/dev/null || echo ' (working tree differs)')"
    echo "started: $(date -d "@$START" '+%Y-%m-%dT%H:%M:%S'); asked: $HOURS h; run: $(awk -v s=$(($(now) - START)) 'BEGIN { printf "%.3f h (%d s)", s / 3600, s }')"
    echo "domain: $DOMAIN (ports $PORT_LO..$PORT_HI); participant: $PARTICIPANT of $PROFILES"
    echo "load: $LOAD busy loops, nice $LOAD_NICE"
    echo "chunks: $CHUNK started: $CHUNKS_OK completed, $CHUNKS_FAILED failed, $CHUNKS_HUNG hung (killed), $CHUNKS_CUT cut (end of run or restart); nominal wall time $(expected_chunk_s) s, limit $(chunk_timeout) s"
    echo "episodes: $EPISODES_DONE (chunks of $EPISODES x $STEPS steps); homings: $HOMES, $HOMES_OK reached home; commands checked by the client: $COMMANDS_CHECKED"
    echo "simulator: $((SIM_CMDS_DONE + SIM_CMDS_GEN)) commands accepted, $((SIM_LATE_DONE + SIM_LATE_GEN)) dropped as a period late, $((SIM_TIMEOUTS_DONE + SIM_TIMEOUTS_GEN)) lock-step timeouts (its status lines, all generations); service generations: $GEN"
    echo "watchdog (simulator): $WD_STALLS stalls, $WD_RECOVERY_LINES re-creations ('the command reader is re-created'), $WD_BACK 'arrive again'; heartbeat 'cmd stalls' of the current generation: $WD_GEN_STATUS"
    echo "suspected stalls: $suspected ($SUSPECT_FAILED chunks failed, $SUSPECT_HUNG chunks hung, $SUSPECT_FROZEN accepted-command count frozen: $FROZEN_LATE with commands dropped as late, $FROZEN_SILENT silent)"
    echo "service exits: $SERVICE_EXITS"
    echo "captures: ${CAPTURE_DIRS[*]:-none}"
    [[ -n $drops_now ]] && echo "socket drops (ss -uamp skmem d): $drops_now"
    [[ -n ${FINAL_DROPS:-} ]] && echo "socket drops (ss -uamp skmem d): $FINAL_DROPS"
    [[ -n ${SHM_NOTE:-} ]] && echo "shared memory: $SHM_NOTE"
    echo "result: $( ((stalls + suspected)) && echo "STALL ($stalls watchdog, $suspected suspected)" || echo 'no stall')"
    echo
    echo "command lines:"
    echo "  simulator:  $(quote "${SIM_CMD[@]}")"
    echo "  safety:     $(quote "${SAFETY_CMD[@]}")"
    echo "  test agent: $(quote "${AGENT_CMD[@]}")"
    echo "  chunk:      $(quote "${CLIENT_CMD[@]}")"
    echo "  load:       $LOAD x $(quote "${LOAD_CMD[@]}")"
    ((SNIFF)) && echo "  sniffer:    $(quote "${SNIFF_CMD[@]}") | awk (ports $PORT_LO..$PORT_HI) > sniff/win-NNNNN.txt, the last $SNIFF_KEEP kept"
    echo "  this run:   $(quote "$0" "${ORIG_ARGS[@]}")"
    echo
    echo "simulator config ($SIM_CONFIG):"
    sed 's/^/  /' "$SIM_CONFIG"
  } >"$f.tmp" && mv "$f.tmp" "$f"
}

# ---- the end, however it comes
cleanup() {
  local rc=$? p
  trap - EXIT INT TERM HUP
  STOPPING=1
  if [[ -n $CLIENT_PID ]]; then
    stop_pid "$CLIENT_PID" 10
    end_chunk $? cut
  fi
  if [[ -n $SIM_PID ]]; then
    FINAL_DROPS="simulator $(drops_of "$SIM_PID"), safety $(drops_of "$SAFETY_PID"), test agent $(drops_of "$AGENT_PID") (generation $GEN, at the end)"
    ss_ours >"$OUT/ss-uamp-end.txt"
    stop_services
  fi
  for p in ${LOAD_PIDS[@]+"${LOAD_PIDS[@]}"}; do kill -TERM "$p" 2>/dev/null; done
  for p in ${LOAD_PIDS[@]+"${LOAD_PIDS[@]}"}; do wait "$p" 2>/dev/null; done
  if [[ -n $SNIFF_PGID ]]; then
    kill -TERM -- "-$SNIFF_PGID" 2>/dev/null
    sleep 0.3
    kill -KILL -- "-$SNIFF_PGID" 2>/dev/null
    wait "$SNIFF_PGID" 2>/dev/null
  fi
  poll_pending all
  # Shared memory: these participants have none; if a file of this domain's ports is there, say so and clean.
  local shm
  shm=$(ls /dev/shm 2>/dev/null | awk -v lo="$PORT_LO" -v hi="$PORT_HI" 'match($0, /fastrtps_port[0-9]+/) { p = substr($0, RSTART + 13, RLENGTH - 13) + 0; if (p >= lo && p <= hi) print }')
  if [[ -n $shm ]]; then
    SHM_NOTE="files of this domain were in /dev/shm ($(echo $shm)): fastdds shm clean run"
    fastdds shm clean >/dev/null 2>&1
  else
    SHM_NOTE="none used (no /dev/shm file of this domain's ports)"
  fi
  for p in "$OUT"/stall-*/win-*.txt "$OUT"/exit-*/win-*.txt; do [[ -f $p ]] && nice gzip -f -1 "$p"; done
  ((FINISHED)) || event "interrupted (status $rc) after $(($(now) - START)) s"
  summary final
  exec 9>&-
  local stalls=$((WD_STALLS + SUSPECT_FAILED + SUSPECT_HUNG + SUSPECT_FROZEN)) code=0
  if ((stalls)); then code=1; elif ((SERVICE_EXITS || START_FAILED)); then code=2; fi
  say "done ($OUT/summary.txt):"
  grep -E '^(started|chunks|episodes|watchdog|suspected|socket drops|result):' "$OUT/summary.txt" | sed 's/^/  /'
  exit "$code"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

say "lockstep-stress: $HOURS h, domain $DOMAIN, load $LOAD, out $OUT"
start_load
start_sniff
start_services || { START_FAILED=1; exit 2; }
summary running

while (($(now) < END)); do
  poll_sim_log
  # A service that exits ends the generation: capture, restart.
  for p in sim:$SIM_PID safety:$SAFETY_PID agent:$AGENT_PID; do
    if ! kill -0 "${p#*:}" 2>/dev/null; then
      wait "${p#*:}"; st=$?
      SERVICE_EXITS=$((SERVICE_EXITS + 1))
      capture exit "generation $GEN: ${p%%:*} (pid ${p#*:}) exited with status $st"
      if [[ -n $CLIENT_PID ]]; then stop_pid "$CLIENT_PID" 10; end_chunk $? restart; fi
      stop_services
      ((SERVICE_EXITS <= 5)) || { event "more than 5 service exits: giving up"; exit 2; }
      start_services || { START_FAILED=1; exit 2; }
      continue 2
    fi
  done
  if [[ -z $CLIENT_PID ]]; then
    if ((CONSECUTIVE_FAILS >= 2)); then
      event "two failed or hung chunks in a row: the services are restarted"
      stop_services
      start_services || { START_FAILED=1; exit 2; }
      CONSECUTIVE_FAILS=0
    fi
    start_chunk
  elif ! kill -0 "$CLIENT_PID" 2>/dev/null; then
    wait "$CLIENT_PID"; end_chunk $? "done"
  elif (($(now) - CHUNK_START > CHUNK_LIMIT)); then
    SUSPECT_HUNG=$((SUSPECT_HUNG + 1))
    capture hung "chunk $CHUNK still runs after $(($(now) - CHUNK_START)) s (limit $CHUNK_LIMIT s)"
    stop_pid "$CLIENT_PID" 10
    end_chunk $? hung
  fi
  poll_pending
  if (($(now) >= NEXT_SUMMARY)); then summary running; NEXT_SUMMARY=$(($(now) + SUMMARY_EVERY)); fi
  sleep 1
done
FINISHED=1
event "the $HOURS h are spent"
exit 0
