#!/usr/bin/env bash
# Smoke test of a real SocketCAN vcan0: run it where vcan0 is up, i.e. on a
# host that has vcan, or here inside the VM:  tools/vcan-vm -- tests/vcan/smoke.sh
#
#  1. vcan0 exists and is up
#  2. can-utils: candump receives what cansend sends (standard, extended, RTR)
#  3. python-can (the project's .venv) round trip: FRAMES frames sent on one
#     socketcan bus, echoed back by a second bus (bursts of 64 in flight),
#     each checked for loss, corruption, duplicates and order.
#
# Prints "SMOKE-RESULT key=value ..." lines for tests/python/test_vcan_vm.py,
# and exits 0 only when every check passed.
# Environment: SMOKE_IF (default vcan0), SMOKE_FRAMES (default 20000),
#              SMOKE_PY (default <repo>/.venv/bin/python).
set -u
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
IF="${SMOKE_IF:-vcan0}"
FRAMES="${SMOKE_FRAMES:-20000}"
PY="${SMOKE_PY:-$ROOT/.venv/bin/python}"
fail=0
pass=0
ok()  { echo "smoke: PASS $*"; pass=$((pass + 1)); }
bad() { echo "smoke: FAIL $*"; fail=$((fail + 1)); }
t_start=$(date +%s.%N)

# ---- 1. interface ------------------------------------------------------------
if flags=$(cat "/sys/class/net/$IF/flags" 2>/dev/null) && [ $((flags & 1)) -eq 1 ]; then
    ok "$IF is up ($(ip -brief link show "$IF" 2>/dev/null | tr -s ' '))"
else
    bad "$IF missing or down"
    echo "smoke: $pass passed, $fail failed"
    exit 1
fi

# ---- 2. can-utils ------------------------------------------------------------
if command -v cansend >/dev/null && command -v candump >/dev/null; then
    tmp=$(mktemp -d)
    # -n 3: stop after three frames; timeout: never hang if frames get lost
    timeout 30 candump -L -n 3 "$IF" > "$tmp/dump" 2> "$tmp/err" &
    dump_pid=$!
    # wait until candump's socket is registered on the interface
    for _ in $(seq 1 100); do
        grep -qs " $IF " /proc/net/can/rcvlist_all && break
        sleep 0.1
    done
    sleep 0.2
    cansend "$IF" 123#DEADBEEF
    cansend "$IF" 1ABCDEF0#0102030405060708
    cansend "$IF" 7FF#R
    wait "$dump_pid"; rc=$?
    got=$(awk '{print $3}' "$tmp/dump" | tr '\n' ' ')
    want="123#DEADBEEF 1ABCDEF0#0102030405060708 7FF#R "
    if [ "$rc" -eq 0 ] && [ "$got" = "$want" ]; then
        ok "cansend -> candump: $got"
    else
        bad "cansend -> candump (candump exit $rc): got '$got' want '$want' $(cat "$tmp/err")"
    fi
    rm -rf "$tmp"
else
    bad "can-utils (cansend, candump) not installed: apt-get install can-utils"
fi

# ---- 3. python-can round trip -----------------------------------------------
if [ -x "$PY" ]; then
    "$PY" - "$IF" "$FRAMES" <<'EOF'
import sys, time
import can

# One thread, no GIL hand-offs (slow under TCG): send a burst of WINDOW frames
# on bus A, bus B receives and echoes each, bus A receives the echoes; repeat.
ifname, total = sys.argv[1], int(sys.argv[2])
WINDOW = 64                 # frames in flight; far below the socket queue sizes
REQ, ECHO = 0x321, 0x322
a = can.Bus(interface="socketcan", channel=ifname, can_filters=[{"can_id": ECHO, "can_mask": 0x7FF}])
b = can.Bus(interface="socketcan", channel=ifname, can_filters=[{"can_id": REQ, "can_mask": 0x7FF}])
err = {"bad": 0, "dup": 0, "order": 0, "tx_retry": 0, "lost_req": 0}
seen = bytearray(total)
rtt = []


def payload(i):
    return i.to_bytes(4, "little") + bytes((i * 7 + k) & 0xFF for k in range(4))


def send(bus, msg):
    for _ in range(1000):
        try:
            bus.send(msg, timeout=1.0)
            return
        except can.CanOperationError:      # ENOBUFS: tx queue full, retry
            err["tx_retry"] += 1
            time.sleep(0.001)
    raise SystemExit("send kept failing")


t0 = time.perf_counter()
last = -1
for base in range(0, total, WINDOW):
    n = min(WINDOW, total - base)
    t_burst = time.perf_counter()
    for i in range(base, base + n):
        send(a, can.Message(arbitration_id=REQ, data=payload(i), is_extended_id=False))
    for _ in range(n):
        m = b.recv(2.0)
        if m is None:
            err["lost_req"] += 1
            break
        send(b, can.Message(arbitration_id=ECHO, data=m.data, is_extended_id=False))
    for _ in range(n):
        m = a.recv(2.0)
        if m is None:
            break
        seq = int.from_bytes(m.data[:4], "little") if len(m.data) == 8 else total
        if seq >= total or bytes(m.data) != payload(seq):
            err["bad"] += 1
            continue
        if seen[seq]:
            err["dup"] += 1
            continue
        seen[seq] = 1
        if seq < last:
            err["order"] += 1
        last = seq
    rtt.append((time.perf_counter() - t_burst) / n)
secs = time.perf_counter() - t0
a.shutdown()
b.shutdown()
received = sum(seen)
rtt.sort()
print("SMOKE-RESULT python-can frames=%d received=%d drops=%d bad=%d dup=%d order=%d tx_retry=%d "
      "seconds=%.3f round_trips_per_s=%.0f us_per_round_trip_p50=%.0f max=%.0f python=%s python_can=%s"
      % (total, received, total - received, err["bad"], err["dup"], err["order"], err["tx_retry"],
         secs, received / secs if secs else 0, rtt[len(rtt) // 2] * 1e6, rtt[-1] * 1e6,
         sys.version.split()[0], can.__version__))
sys.exit(0 if received == total and not (err["bad"] or err["dup"] or err["order"]) else 1)
EOF
    rc=$?
    if [ "$rc" -eq 0 ]; then ok "python-can round trip of $FRAMES frames"; else bad "python-can round trip (exit $rc)"; fi
else
    bad "no project python at $PY (make venv)"
fi

t_end=$(date +%s.%N)
echo "SMOKE-RESULT wall seconds=$(awk -v a="$t_start" -v b="$t_end" 'BEGIN{printf "%.2f", b-a}') where=$([ -n "${VCAN_VM_GUEST:-}" ] && echo vm || echo host)"
echo "smoke: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
