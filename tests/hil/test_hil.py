#!/usr/bin/python3
"""HIL over the UDP CAN backend: aware-hil (the executive) and aware hil-bridge (the simulated rig)
as two processes on one multicast group.

clean  the same short flight as `aware sim` with the same LiDAR decimation: the metrics agree
       within the stated tolerance (APE RMSE within 5 cm of each other and both under 10 cm in the
       feature-rich building scene; path length within 15 %), no frame lost or refused. The
       executive and the rig record the flight (--record); `aware replay` feeds every recorded input
       back (the rig's recording, with its truth, gives the replayed stack's APE).
mount  a 30 deg pitched-down LiDAR, offset from the body origin, told to both processes with --mount
       (the configuration aware sim and aware-fc read too): it flies as well as a level one.
faults the rig drops, duplicates and corrupts a few per cent of its frames and withholds the pilot
       for 2 s: the executive survives, counts what it refused, and the flight ends without a
       collision or a divergence.
fc     the flight board (aware-fc: SCHED_FIFO, pinned, memory locked) against the rig: ODOMETRY for every IMU
       sample, the board's part (from the IMU frame's arrival to the send) and the round trip at the rig (from
       the IMU frame's send to the ODOMETRY frame's arrival) p99 within 1 ms. Skipped where the system refuses
       real-time scheduling (the latency is then not what a flight board has).
bench  `aware bench timing` with the ODOMETRY thread on the bus while the executive runs on the main thread:
       an ODOMETRY frame for every IMU frame, and its age from the IMU stamp at a peer on the bus p99
       within 1 ms (issue 29's target).
Exit 77 (skipped) where this host cannot loop IPv4 multicast back to itself.
"""
import json
import socket
import struct
import subprocess
import sys
import tempfile

BIN = sys.argv[1]       # build/bin
MODE = sys.argv[2]      # clean | faults | mount | fc | bench
GROUP, PORT = "239.74.163.31", {"clean": 43231, "faults": 43232, "mount": 43233, "fc": 43234, "bench": 43235}[MODE]
MOUNT = "lidar_rpy_deg=0,30,0 lidar_xyz_m=0.1,0,-0.05"
SPEC = f"udp:{GROUP}:{PORT}"
DURATION = 10.0
MAX_RIG_LAG_MS = 50.0  # beyond this the rig did not keep real time (e.g. a sanitizer build)


def multicast_loops():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    rx.bind(("", PORT))
    rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton(GROUP) + struct.pack("@I", 0))
    rx.settimeout(1.0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.sendto(b"probe", (GROUP, PORT))
    try:
        return rx.recv(64) == b"probe"
    except OSError:
        return False
    finally:
        rx.close()
        tx.close()


def hil_flight(out, extra, exe_extra=(), executive=None):
    """The rig against an executive (default aware-hil): the rig's metrics, the executive's summary and stderr."""
    command = executive or [f"{BIN}/aware-hil", "--can", SPEC, "--rig-timeout", "2", "--quiet", *exe_extra]
    exe = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    bridge = subprocess.run([f"{BIN}/aware", "hil-bridge", "--can", SPEC, "--scene", "building", "--duration",
                             str(DURATION), "--out", out] + extra, capture_output=True, text=True, timeout=120)
    try:
        ex_out, ex_err = exe.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        exe.kill()
        raise AssertionError(f"{command[0]} did not end after the rig stopped")
    assert exe.returncode == 0, f"{command[0]} failed: {ex_err}"
    assert bridge.returncode == 0, f"hil-bridge failed: {bridge.stderr}"
    return json.load(open(f"{out}/metrics.json")), json.loads(ex_out.strip().splitlines()[-1]), ex_err


def flight_summary(m):
    keys = ("collisions", "min_clearance_m", "diverged", "ape_rmse_m", "deadline_misses", "frame_ms_p99",
            "rig_lag_max_ms", "setpoints_rx", "setpoints_hold", "status_not_nominal")
    return ", ".join(f"{k} {m.get(k)}" for k in keys)


def main():
    if not multicast_loops():
        print("SKIP: this host does not loop IPv4 multicast back")
        return 77
    tmp = tempfile.mkdtemp(prefix="aware_hil_")
    if MODE == "clean":
        hil, ex, _ = hil_flight(f"{tmp}/hil", ["--record", f"{tmp}/rig.mcap"], ["--record", f"{tmp}/hil.mcap"])
        # The rig's recording (what it sent, and the truth) flies a stack on a laptop, evaluated.
        rig = subprocess.run([f"{BIN}/aware", "replay", f"{tmp}/rig.mcap", "--method", "static:500", "--out",
                              f"{tmp}/rig_replay"], capture_output=True, text=True, timeout=120)
        assert rig.returncode == 0, f"aware replay of the rig's recording failed: {rig.stderr}"
        rr = json.load(open(f"{tmp}/rig_replay/metrics.json"))
        print(f"rig recording replayed: APE RMSE {rr['ape_rmse_m']} m over {rr['path_length_m']} m, {rr['scans']} scans")
        assert rr["scans"] == ex["scans"] and rr["ape_rmse_m"] is not None and rr["ape_rmse_m"] < 0.10, rr
        rep = subprocess.run([f"{BIN}/aware", "replay", f"{tmp}/hil.mcap", "--out", f"{tmp}/replay"],
                             capture_output=True, text=True, timeout=120)
        assert rep.returncode == 0, f"aware replay failed: {rep.stderr}"
        r = json.load(open(f"{tmp}/replay/metrics.json"))
        print(f"recording: {ex['record_bytes']} bytes, {ex['record_records']} records, {ex['record_dropped']} dropped, "
              f"queue high water {ex['record_queue_high_water']} bytes; replay {r['replay_speed']:.1f}x real time, "
              f"{r['replay_outputs_compared']} outputs compared ({r['replay_outputs_differ']} differ: the board's "
              f"compute took real time)")
        # Everything the executive took in is in the recording and replays: the same samples, scans, commands.
        assert ex["record_dropped"] == 0 and r["recording_complete"], (ex["record_dropped"], r["recording_problem"])
        assert (r["imu_samples"], r["scans"], r["pilot_commands"]) == (ex["imu_rx"], ex["scans"], ex["pilot_rx"]), r
        assert not r["diverged"] and r["lio_resets"] == 0 and r["bad_messages"] == 0, r
        sil_dir = f"{tmp}/sil"
        subprocess.run([f"{BIN}/aware", "sim", "--scene", "building", "--method", "static:500", "--duration",
                        str(DURATION), "--lidar-points", "3500", "--out", sil_dir], check=True, capture_output=True)
        sil = json.load(open(f"{sil_dir}/metrics.json"))
        print(f"SIL: APE RMSE {sil['ape_rmse_m']:.4f} m, path {sil['path_length_m']:.2f} m")
        print(f"HIL: APE RMSE {hil['ape_rmse_m']:.4f} m, path {hil['path_length_m']:.2f} m, frame p99 "
              f"{hil['frame_ms_p99']} ms, decision p99 {hil['decision_ms_p99']} ms, {hil['lidar_frames_tx']} LiDAR frames")
        print(f"executive: {json.dumps(ex)}")
        print(f"ODOMETRY: {hil['odometry_rx']} frames ({ex['odometry_tx']} sent), velocity RMSE "
              f"{hil['odometry_vel_rmse_m_s']} m/s (body frame, against the truth at each IMU stamp), latency from the "
              f"IMU stamp p50 {hil['odometry_latency_us_p50']} us, p99 {hil['odometry_latency_us_p99']} us; age at the rig from "
              f"its IMU frame's send p50 {hil['odometry_age_us_p50']} us, p99 {hil['odometry_age_us_p99']} us")
        # ODOMETRY: the executive's ODOMETRY thread sends one frame per IMU frame as it arrives, each matched to
        # the truth at its IMU stamp. Latencies are printed, not checked here: from the stamp they include how
        # late the rig sent the sample (it falls behind real time while it renders a scan), and aware-hil runs
        # without real-time priority (aware-fc gives the thread SCHED_FIFO above the executive).
        print(f"ODOMETRY thread: from the IMU frame's arrival to the send p99 {ex['odometry_own_latency_p99_us']} us, "
              f"max {ex['odometry_own_latency_max_us']} us; the rig lagged real time by up to {hil['rig_lag_max_ms']:.1f} ms")
        assert hil["odometry_rx"] == ex["odometry_tx"], "ODOMETRY frames lost on a clean loopback bus"
        assert hil["odometry_matched"] > 0.95 * hil["odometry_rx"], (hil["odometry_matched"], hil["odometry_rx"])
        # The transport: nothing lost or refused on a clean loopback bus.
        assert ex["sector_crc_failures"] == 0 and ex["frames_malformed"] == 0 and ex["sectors_abandoned"] == 0
        assert ex["sectors_rx"] == hil["sectors_tx"], "sectors lost on a clean loopback bus"
        assert not hil["diverged"] and hil["collisions"] == 0, flight_summary(hil)
        if hil["rig_lag_max_ms"] > MAX_RIG_LAG_MS:
            print(f"NOTE: the rig fell {hil['rig_lag_max_ms']:.0f} ms behind real time (a sanitizer build?): "
                  f"the flight is not comparable with SIL and its {hil['deadline_misses']} deadline misses say "
                  "more about this host than the executive, so only the transport was checked")
            return 0
        assert hil["deadline_misses"] == 0
        # In real time: an ODOMETRY frame for (nearly) every IMU sample, its velocity close to the truth.
        assert hil["odometry_rx"] > 0.9 * 200 * DURATION, hil["odometry_rx"]
        assert hil["odometry_vel_rmse_m_s"] < 0.1, hil["odometry_vel_rmse_m_s"]
        # The flight: the same as in-process SIL within the tolerance.
        assert hil["ape_rmse_m"] < 0.10 and sil["ape_rmse_m"] < 0.10, (hil["ape_rmse_m"], sil["ape_rmse_m"])
        assert abs(hil["ape_rmse_m"] - sil["ape_rmse_m"]) < 0.05
        assert abs(hil["path_length_m"] - sil["path_length_m"]) < 0.15 * sil["path_length_m"]
    elif MODE == "fc":
        hil, ex, fc_err = hil_flight(f"{tmp}/fc", [], executive=[f"{BIN}/aware-fc", f"can={SPEC}", "rig_timeout=2"])
        print(next((l for l in fc_err.splitlines() if "SCHED_FIFO" in l), "aware-fc: no real-time set-up line"))
        print(f"ODOMETRY: {hil['odometry_rx']} frames, age at the rig from its IMU frame's send p50 "
              f"{hil['odometry_age_us_p50']:.0f} us, p99 {hil['odometry_age_us_p99']:.0f} us, max "
              f"{hil['odometry_age_us_max']:.0f} us; latency field (through the one-way clock sync, so relative to "
              f"the quickest transfer) p50 {hil['odometry_latency_us_p50']} us, "
              f"p99 {hil['odometry_latency_us_p99']} us; from the frame's arrival p99 {ex['odometry_own_latency_p99_us']} "
              f"us, max {ex['odometry_own_latency_max_us']} us; velocity RMSE {hil['odometry_vel_rmse_m_s']} m/s; "
              f"the rig lagged up to {hil['rig_lag_max_ms']:.1f} ms")
        assert not hil["diverged"] and hil["collisions"] == 0, flight_summary(hil)
        assert hil["odometry_rx"] == ex["odometry_tx"], "ODOMETRY frames lost on a clean loopback bus"
        if "SCHED_FIFO yes" not in fc_err:
            print("SKIP: the system refuses SCHED_FIFO here, so the latency is not a flight board's")
            return 77
        if hil["rig_lag_max_ms"] > MAX_RIG_LAG_MS:
            print(f"NOTE: the rig fell {hil['rig_lag_max_ms']:.0f} ms behind real time (a sanitizer build?): its "
                  "IMU stamps are late, so only the transport was checked")
            return 0
        assert hil["odometry_rx"] > 0.9 * 200 * DURATION, hil["odometry_rx"]
        # The board's part, and the round trip a flight controller sees: from the IMU frame's send to the ODOMETRY
        # frame's arrival at the rig, both on the rig's clock. (The frame's latency field goes through the one-way
        # clock sync, relative to the quickest transfer: printed only.)
        assert ex["odometry_own_latency_p99_us"] <= 1000, ex
        assert hil["odometry_age_us_p99"] <= 1000, hil["odometry_age_us_p99"]
        assert hil["odometry_vel_rmse_m_s"] < 0.1 and hil["ape_rmse_m"] < 0.10, flight_summary(hil)
    elif MODE == "bench":
        b = subprocess.run([f"{BIN}/aware", "bench", "timing", "--frames", "300", "--json", "--odometry-bus", SPEC],
                           capture_output=True, text=True, timeout=300)
        assert b.returncode == 0, f"aware bench timing failed: {b.stderr}"
        t = json.loads(b.stdout)
        assert "odometry_bus_skipped" not in t, t.get("odometry_bus_skipped")
        print(f"ODOMETRY over {t['odometry_bus']}: {t['odometry_bus_imu_sent']} IMU frames, "
              f"{t['odometry_bus_odometry_sent']} ODOMETRY sent, {t['odometry_bus_received']} received; age from the IMU "
              f"stamp p50 {t['odometry_bus_latency_us_p50']} us, p99 {t['odometry_bus_latency_us_p99']} us, max "
              f"{t['odometry_bus_latency_us_max']} us; the thread's part p99 {t['odometry_bus_own_us_p99']} us; the "
              f"executive's decision p99 {t['decision_ms_p99']} ms meanwhile")
        # The executive runs faster than real time here, the IMU at 200 Hz of the wall: a second at least.
        assert t["odometry_bus_imu_sent"] >= 200, t["odometry_bus_imu_sent"]
        # Every IMU frame answered and heard on a clean loopback bus.
        assert t["odometry_bus_received"] == t["odometry_bus_odometry_sent"] == t["odometry_bus_imu_sent"], t
        assert t["odometry_bus_latency_us_p99"] <= 1000, t["odometry_bus_latency_us_p99"]
    elif MODE == "mount":
        hil, ex, _ = hil_flight(f"{tmp}/hil", ["--mount", MOUNT], ["--mount", MOUNT])
        print(f"HIL, LiDAR pitched 30 deg down: APE RMSE {hil['ape_rmse_m']:.4f} m, path {hil['path_length_m']:.2f} m")
        assert ex["sector_crc_failures"] == 0 and ex["frames_malformed"] == 0
        assert not hil["diverged"] and hil["collisions"] == 0, flight_summary(hil)
        if hil["rig_lag_max_ms"] <= MAX_RIG_LAG_MS:
            assert hil["ape_rmse_m"] < 0.10, hil["ape_rmse_m"]
    else:
        hil, ex, _ = hil_flight(f"{tmp}/hil", ["--drop", "0.01", "--duplicate", "0.02", "--corrupt", "0.01",
                                            "--pilot-loss"])
        print(f"HIL with faults: APE RMSE {hil['ape_rmse_m']:.4f} m, injected drop {hil['frames_dropped']} "
              f"dup {hil['frames_duplicated']} corrupt {hil['frames_corrupted']}")
        print(f"executive: {json.dumps(ex)}")
        assert hil["frames_dropped"] > 0 and hil["frames_duplicated"] > 0 and hil["frames_corrupted"] > 0
        assert ex["duplicates"] > 0, "duplicated LiDAR frames were not recognised"
        assert ex["sector_crc_failures"] + ex["sectors_abandoned"] > 0, "damaged sectors were not refused"
        assert not hil["diverged"] and hil["collisions"] == 0, flight_summary(hil)
        assert hil["ape_rmse_m"] < 0.5
        assert hil["status_not_nominal"] > 0, "the 2 s pilot loss did not show as a safe action in STATUS"
        assert hil["status_pilot_stale"] > 0, "the 2 s pilot loss did not set the pilot-stale flag in STATUS"
    return 0


if __name__ == "__main__":
    sys.exit(main())
