#!/usr/bin/env bash
# Conformance from outside: drives build/bin/plc-sim with the third-party Modbus client mbpoll
# through ENABLE, HOME and a synchronised S-curve MOVE, checking the registers read back.
# usage: plc_mbpoll_test.sh PLC_SIM [MBPOLL]
set -euo pipefail
SIM=${1:?usage: plc_mbpoll_test.sh PLC_SIM [MBPOLL]}
MBPOLL=${2:-mbpoll}
WORK=$(mktemp -d)
SIM_PID=
cleanup() {
  if [[ -n "$SIM_PID" ]]; then kill "$SIM_PID" 2>/dev/null || true; wait "$SIM_PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; echo "--- plc-sim log ---" >&2; cat "$WORK/sim.err" >&2 || true; exit 1; }

# Start near the home sensors (q1 −175° + 0.3°, q2/q3 5 mm + 2 mm) so homing takes about a second.
"$SIM" --port 0 --seed 7 --start -3049090,7000,7000 >"$WORK/sim.out" 2>"$WORK/sim.err" &
SIM_PID=$!
for _ in $(seq 100); do [[ -s "$WORK/sim.out" ]] && break; sleep 0.05; done
PORT=$(head -n1 "$WORK/sim.out")
[[ "$PORT" =~ ^[0-9]+$ ]] || fail "plc-sim did not report its port"
echo "plc-sim on port $PORT"

MB=("$MBPOLL" -m tcp -a 1 -p "$PORT" -0 -1 -o 1)
# Registers as "ADDR VALUE" lines.
read_regs() { # TYPE START COUNT
  "${MB[@]}" -t "$1" -r "$2" -c "$3" 127.0.0.1 | sed -n 's/^\[\([0-9]*\)\]:[[:space:]]*\(-\{0,1\}[0-9]*\).*/\1 \2/p'
}
reg() { # TYPE ADDR -> value
  read_regs "$1" "$2" 1 | awk '{print $2}'
}
write_regs() { # START VALUES...
  local start=$1; shift
  "${MB[@]}" -t 4 -r "$start" 127.0.0.1 "$@" >/dev/null || fail "mbpoll write at $start: $*"
}
HB=0
beat() { HB=$(( (HB + 1) % 65536 )); write_regs 1 "$HB"; }
status() { reg 3 0; }
wait_status() { # MASK EXPECTED TIMEOUT_S
  local end=$(( $(date +%s) + $3 )) s
  while (( $(date +%s) < end )); do
    beat
    s=$(status)
    (( (s & $1) == $2 )) && return 0
    sleep 0.02
  done
  fail "STATUS $(status) never had (& $1) == $2"
}

# 1. Generous watchdog first, then the image.
write_regs 2 1000
[[ "$(reg 4 2)" == 1000 ]] || fail "WATCHDOG_MS read back $(reg 4 2)"
[[ "$(reg 3 41)" == 1 ]] || fail "ICD_VERSION $(reg 3 41)"
S=$(status); (( S & 1024 )) || fail "BRAKES not set at start (STATUS $S)"
T0=$(read_regs 3 8 2 | awk '{v[$1]=$2} END {print v[8]*65536+v[9]}')

# 2. ENABLE: CMD, HEARTBEAT, WATCHDOG_MS, AXIS_MASK, SYNC_MODE, PROFILE, CMD_SEQ in one FC16.
HB=1; write_regs 0 1 "$HB" 1000 7 0 0 1
wait_status 1 1 5
[[ "$(reg 3 42)" == 1 && "$(reg 3 43)" == 0 ]] || fail "ENABLE: CMD_ACK $(reg 3 42) CMD_RESULT $(reg 3 43)"
T1=$(read_regs 3 8 2 | awk '{v[$1]=$2} END {print v[8]*65536+v[9]}')
(( T1 > T0 )) || fail "PLC_TIME_MS does not advance ($T0 -> $T1)"

# 3. MOVE before HOME is refused with 8 (not homed) and moves nothing.
HB=$((HB + 1)); write_regs 0 5 "$HB" 1000 7 1 1 2
sleep 0.05
[[ "$(reg 3 42)" == 2 && "$(reg 3 43)" == 8 ]] || fail "MOVE unhomed: CMD_ACK $(reg 3 42) CMD_RESULT $(reg 3 43)"

# 4. HOME all axes.
HB=$((HB + 1)); write_regs 0 3 "$HB" 1000 7 0 0 3
wait_status 2 2 20   # HOMED
wait_status 4 0 5    # not BUSY
[[ "$(reg 3 3)" == 7 ]] || fail "AXIS_HOMED $(reg 3 3)"
read_regs 3 10 6 >/dev/null

# 5. Targets (int32, high word first), then MOVE synchronised S-curve.
"${MB[@]}" -t 4:int -B -r 10 127.0.0.1 -- -3000000 20000 15000 >/dev/null || fail "target write"
TGT=$("${MB[@]}" -t 4:int -B -r 10 -c 3 127.0.0.1 | sed -n 's/^\[\([0-9]*\)\]:[[:space:]]*\(-\{0,1\}[0-9]*\).*/\2/p' | tr '\n' ' ')
[[ "$TGT" == "-3000000 20000 15000 " ]] || fail "TARGET read back '$TGT'"
HB=$((HB + 1)); write_regs 0 5 "$HB" 1000 7 1 1 4
sleep 0.05
[[ "$(reg 3 42)" == 4 && "$(reg 3 43)" == 0 ]] || fail "MOVE: CMD_ACK $(reg 3 42) CMD_RESULT $(reg 3 43)"
wait_status 8 8 20   # IN_POSITION
POS=$("${MB[@]}" -t 3:int -B -r 10 -c 3 127.0.0.1 | sed -n 's/^\[\([0-9]*\)\]:[[:space:]]*\(-\{0,1\}[0-9]*\).*/\2/p' | tr '\n' ' ')
read -r P1 P2 P3 <<<"$POS"
for pair in "$P1 -3000000" "$P2 20000" "$P3 15000"; do
  read -r got want <<<"$pair"
  d=$(( got - want )); (( d < 0 )) && d=$(( -d ))
  (( d <= 10 )) || fail "ACTUAL_POS $got, target $want"
done
SP=$("${MB[@]}" -t 3:int -B -r 22 -c 3 127.0.0.1 | sed -n 's/^\[\([0-9]*\)\]:[[:space:]]*\(-\{0,1\}[0-9]*\).*/\2/p' | tr '\n' ' ')
[[ "$SP" == "-3000000 20000 15000 " ]] || fail "SETPOINT_POS '$SP'"
S=$(status); (( (S & 16) == 0 )) || fail "FAULT set (STATUS $S, FAULT_CODE $(reg 3 1))"

# 6. Protocol checks from outside: a reserved register is refused, nothing changes.
if "${MB[@]}" -t 4 -r 7 127.0.0.1 1 >/dev/null 2>&1; then fail "reserved register 7 accepted"; fi
[[ "$(reg 4 7)" == 0 ]] || fail "reserved register changed"

# 7. Disable: brakes engage.
HB=$((HB + 1)); write_regs 0 0 "$HB"
wait_status 1025 1024 5
echo "PASS: enable, home, move (ACTUAL_POS $POS) via mbpoll"
