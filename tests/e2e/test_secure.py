"""The stack under the shipped secure profile (``config/secure/``, docs/SECURITY.md): mutual
TLS with a CA made for the test, every process with its role's certificate, the router's
deny-by-default access control. The whole task runs; nobody without a certificate of the
CA gets in; a viewer reads but cannot command; a session with a valid certificate but
another role cannot serve the robot's or the planner's keys, nor pass for the robot by its
liveliness. Zenoh drops what the access control denies without an answer: the router's log
names each denial, and the executor's wire log shows what reached it.

Private TLS port per test, chosen at run time; every wait bounded."""

from __future__ import annotations

import json
import subprocess
import threading
from pathlib import Path

import pytest
import zenoh
from harness import BIN, Stack, close_session, make_certs
from rearrange_bridges import protocol as P
from test_e2e import check_success


def operator(s: Stack, role: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """The operator CLI as ``role`` (its certificate from the profile)."""
    return subprocess.run(
        [str(BIN / "operator"), "--robot-id", s.robot_id, "--connect", s.endpoint,
         "--zenoh-config", str(s.profile / f"{role}.json5"), "--wait", "10", *args],
        capture_output=True, text=True, timeout=timeout)


def session_as(s: Stack, role: str, mode: str = "client", gossip: bool = False,
               quic: bool = False) -> zenoh.Session:
    """A zenoh session of the stack's router with ``role``'s profile file and certificate;
    in ``mode`` (``peer`` or ``router``: a member that tries to become part of the routing),
    with gossip scouting on when ``gossip``; on the router's QUIC port (where the stack's
    Python processes connect) when ``quic``, else on its TLS port."""
    c = P.zenoh_config(connect=[s.py_endpoint if quic else s.endpoint],
                       file=str(s.profile / f"{role}.json5"))
    if mode != "client":
        c.insert_json5("mode", json.dumps(mode))
    if gossip:
        c.insert_json5("scouting/gossip", json.dumps(
            {"enabled": True, "multihop": True, "autoconnect": {"router": ["router", "peer"],
                                                                "peer": ["router", "peer"]}}))
    return zenoh.open(c)


def router_log(s: Stack) -> str:
    return (s.tmp / "router.log").read_text()


def commands_received(s: Stack) -> list[dict]:
    """Every operator command that reached the executor (its wire log), on either key."""
    keys = (s.keys.operator_command, s.keys.status_view)
    return [e.get("msg") for e in s.entries() if e.get("dir") == "in" and e.get("key") in keys]


def test_the_whole_task_runs_and_a_viewer_follows_it(tmp_path):
    with Stack(tmp_path, n=6, seed=41, secure=True, time_scale=0.05) as s:
        follow = subprocess.Popen(
            [str(BIN / "operator"), "--robot-id", s.robot_id, "--connect", s.endpoint,
             "--zenoh-config", str(s.profile / "viewer.json5"), "follow"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        task = s.task()
        s.submit(task)
        final = s.wait_done(task["task_id"], 120)
        check_success(s, final, s.truth())
        out, err = follow.communicate(timeout=30)
        assert follow.returncode == 0, (out, err)
        assert '"state":"succeeded"' in out and "event" in out, out
        status = operator(s, "viewer", "status")
        assert status.returncode == 0, status.stderr
        assert json.loads(status.stdout)["status"]["state"] == "succeeded"


def client_file(path: Path, ca: Path, cert: Path | None, key: Path | None) -> str:
    """A client's zenoh file: trusting ``ca``, presenting ``cert`` with ``key`` if given."""
    tls = {"root_ca_certificate": str(ca), "enable_mtls": True}
    if cert is not None and key is not None:
        tls |= {"connect_certificate": str(cert), "connect_private_key": str(key)}
    path.write_text(json.dumps({"connect": {"timeout_ms": 3000},
                                "transport": {"link": {"tls": tls}}}))
    return str(path)


def opens(endpoint: str, file: str) -> bool:
    try:
        close_session(zenoh.open(P.zenoh_config(connect=[endpoint], file=file)))
        return True
    except Exception:  # noqa: BLE001 - zenoh raises its own ZError
        return False


def test_nobody_without_a_certificate_of_the_ca_connects(tmp_path):
    with Stack(tmp_path / "stack", n=2, seed=42, secure=True) as s:
        certs, other = s.certs, make_certs(tmp_path / "other-ca")
        ca = certs / "ca.crt"
        ok = client_file(tmp_path / "ok.json5", ca, certs / "viewer.crt", certs / "viewer.key")
        assert opens(s.endpoint, ok), "the viewer's own certificate is refused"
        cases = {
            "no certificate": client_file(tmp_path / "none.json5", ca, None, None),
            "a certificate of another CA": client_file(
                tmp_path / "other.json5", ca, other / "operator.crt", other / "operator.key"),
            "a certificate with another's key": client_file(
                tmp_path / "mismatch.json5", ca, certs / "operator.crt", certs / "viewer.key"),
            "trusting another CA": client_file(
                tmp_path / "untrusting.json5", other / "ca.crt", certs / "operator.crt",
                certs / "operator.key"),
        }
        for what, f in cases.items():
            assert not opens(s.endpoint, f), f"a client with {what} connected"
        plain = s.endpoint.replace("tls/", "tcp/")
        assert not opens(plain, client_file(tmp_path / "plain.json5", ca, None, None)), \
            "a plain TCP client connected to the TLS port"
        # The stack was not disturbed. One query each, given the time a loaded machine
        # takes to answer over TLS (0.5 s was not always enough with four tests at once).
        assert s._alive(s.keys.executor_alive, 5.0) and s._alive(s.keys.robot_alive, 5.0)


def intruder_cert(certs: Path) -> tuple[Path, Path]:
    """A certificate the CA signed for a name no role has: it connects, and may do nothing."""
    key, csr, crt = certs / "intruder.key", certs / "intruder.csr", certs / "intruder.crt"
    subprocess.run(["openssl", "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                    "-nodes", "-subj", "/CN=intruder", "-keyout", str(key), "-out", str(csr)],
                   check=True, capture_output=True, timeout=30)
    ext = certs / "intruder.ext"
    ext.write_text("extendedKeyUsage=clientAuth\n")
    subprocess.run(["openssl", "x509", "-req", "-in", str(csr), "-CA", str(certs / "ca.crt"),
                    "-CAkey", str(certs / "ca.key"), "-CAcreateserial", "-days", "1",
                    "-extfile", str(ext), "-out", str(crt)],
                   check=True, capture_output=True, timeout=30)
    return crt, key


def test_a_viewer_reads_but_its_commands_have_no_effect(tmp_path):
    with Stack(tmp_path, n=8, seed=43, secure=True, time_scale=0.2) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 1, 120, "a placement")
        other = tmp_path / "other-task.json"
        other.write_text(json.dumps({"task_id": "viewer-task", "goals": []}))
        # Concurrently: each denied command waits out the CLI's answer timeout.
        runs: dict[str, subprocess.CompletedProcess] = {}

        def run(name: str, *args: str) -> None:
            runs[name] = operator(s, "viewer", *args)

        threads = [threading.Thread(target=run, args=a, daemon=True) for a in
                   (("abort", "abort"), ("stop", "stop"), ("submit", "submit", str(other)),
                    ("status", "status"))]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
        st = runs["status"]
        assert st.returncode == 0, st.stderr
        assert json.loads(st.stdout)["status"]["task_id"] == task["task_id"]
        for name in ("abort", "stop", "submit"):
            r = runs[name]
            assert r.returncode == 2, (name, r.returncode, r.stdout, r.stderr)
            assert "did not answer" in r.stderr and "access may be denied" in r.stderr, r.stderr
        final = s.wait_done(task["task_id"], 180)
        check_success(s, final, s.truth())
        assert not any(h["state"] in ("stopped", "aborted") for h in s.history), \
            "a viewer's command took effect"
        # Nothing of the viewer's reached the executor's command key; its status read did,
        # on the read-only key.
        kinds = [(c or {}).get("command", {}).get("kind") for c in commands_received(s)]
        assert kinds.count("submit") == 1 and "abort" not in kinds and "stop" not in kinds, kinds
        assert "status" in kinds, kinds
        log = router_log(s)
        cmd = s.keys.operator_command
        assert f"unauthorized to Query (ingress) on {cmd}" in log, log
        # A certificate of the CA whose name no role has: not even the executor is seen.
        crt, key = intruder_cert(s.certs)
        f = client_file(tmp_path / "intruder.json5", s.certs / "ca.crt", crt, key)
        r = subprocess.run([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                            s.endpoint, "--zenoh-config", f, "--wait", "2", "status"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "no executor" in r.stderr, (r.returncode, r.stderr)
        assert "did not match any configured ACL subject" in router_log(s)


class Rogue:
    """A session with a valid certificate of another role (the worst case inside the
    network: a stolen operator laptop) that tries to be the robot and the planner: it
    declares their queryables and answers every query with a refusal naming itself, holds
    a robot liveliness token, and publishes robot heartbeats and results."""

    def __init__(self, s: Stack, role: str = "operator", mode: str = "client",
                 gossip: bool = False, quic: bool = False):
        self.asked: list[str] = []
        self.session = session_as(s, role, mode, gossip, quic)
        k = s.keys
        self.queryables = [self.session.declare_queryable(key, self._answer)
                           for key in (k.action_goal, k.action_cancel, k.observe,
                                       k.robot_status, k.plan_request, k.plan_cancel)]
        self.token = self.session.liveliness().declare_token(
            P.Keys.token(k.robot_alive, self.session))
        self.keys = k

    def _answer(self, query) -> None:
        self.asked.append(str(query.key_expr))
        query.reply(query.key_expr, json.dumps({"v": P.VERSION, "rogue": True}))

    def publish(self) -> None:
        self.session.put(self.keys.robot_heartbeat, json.dumps({"v": P.VERSION, "rogue": 1}))
        self.session.put(self.keys.action_result, json.dumps({"v": P.VERSION, "rogue": 1}))

    def close(self) -> None:
        close_session(self.session)


def test_a_rogue_session_cannot_serve_the_robot_or_the_planner(tmp_path):
    with Stack(tmp_path, n=6, seed=44, secure=True, time_scale=0.05) as s:
        rogue = Rogue(s)
        try:
            rogue.publish()
            task = s.task()
            s.submit(task)
            final = s.wait_done(task["task_id"], 120)
            check_success(s, final, s.truth())
            rogue.publish()
        finally:
            rogue.close()
        assert rogue.asked == [], f"the rogue was asked: {rogue.asked}"
        wire = (s.tmp / "executor.jsonl").read_text()
        assert "rogue" not in wire, "something of the rogue's reached the executor"
        log = router_log(s)
        for key in (s.keys.action_goal, s.keys.action_cancel, s.keys.plan_request,
                    s.keys.plan_cancel):
            assert f"unauthorized to Declare Queryable (ingress) on {key}" in log, log
        assert f"unauthorized to Liveliness Token (ingress) on {s.keys.robot_alive[:-3]}" in log


def test_a_rogue_in_router_or_peer_mode_with_gossip_is_held_to_its_role(tmp_path):
    """A viewer's and an operator's certificate in sessions of router and of peer mode with
    gossip scouting on (the way a member might try to join the routing, learn the others'
    locators and link to them past the router) serve the robot's and the planner's keys,
    hold a robot token and publish as the robot: the router holds each to its role as it
    holds a client (no query reaches them, nothing of theirs reaches the executor), and the
    task runs to its end. The viewer's sessions come by the router's QUIC port, the
    operator's by its TLS port: the access control is the same on both links."""
    with Stack(tmp_path, n=4, seed=48, secure=True, time_scale=0.05) as s:
        rogues = [Rogue(s, role=role, mode=mode, gossip=True, quic=role == "viewer")
                  for role in ("viewer", "operator") for mode in ("router", "peer")]
        try:
            for r in rogues:
                r.publish()
            task = s.task()
            s.submit(task)
            final = s.wait_done(task["task_id"], 120)
            check_success(s, final, s.truth())
            for r in rogues:
                r.publish()
        finally:
            for r in rogues:
                r.close()
        assert all(r.asked == [] for r in rogues), [r.asked for r in rogues]
        wire = (s.tmp / "executor.jsonl").read_text()
        assert "rogue" not in wire, "something of a rogue's reached the executor"
        log = router_log(s)
        denied = log.count(f"unauthorized to Declare Queryable (ingress) on {s.keys.action_goal}")
        assert denied >= len(rogues), log[-3000:]
        assert f"unauthorized to Put (ingress) on {s.keys.robot_heartbeat}" in log, log[-3000:]


def test_a_session_reusing_the_bridge_s_session_id_neither_replaces_nor_joins_it(tmp_path):
    """A viewer's certificate in a session that takes the bridge's zenoh session id (read off
    the robot's liveliness token) tries to connect while a task runs: the router refuses it
    (a session of that id is open), does not give it the bridge's place (the robot's token
    never goes, the dead-man never fires), and the task runs to its end."""
    with Stack(tmp_path, n=4, seed=49, secure=True, time_scale=0.1) as s:
        watcher = session_as(s, "operator")
        tokens = [str(r.ok.key_expr) for r in watcher.liveliness().get(s.keys.robot_alive,
                                                                       timeout=5) if r.ok]
        assert len(tokens) == 1, tokens
        bridge_zid = tokens[0].rsplit("/", 1)[1]
        changes: list[str] = []
        sub = watcher.liveliness().declare_subscriber(
            s.keys.robot_alive, lambda sample: changes.append(f"{sample.kind}"))
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 1, 120, "a placement")
        def with_id(zid: str | None) -> zenoh.Config:
            c = P.zenoh_config(connect=[s.endpoint], file=str(s.profile / "viewer.json5"))
            c.insert_json5("connect/timeout_ms", "3000")
            if zid is not None:
                c.insert_json5("id", json.dumps(zid))
            return c

        try:
            # The same viewer, its own id: it connects (the refusal below is the id's).
            close_session(zenoh.open(with_id(None)))
            with pytest.raises(zenoh.ZError, match="Unable to connect"):
                zenoh.open(with_id(bridge_zid))
            final = s.wait_done(task["task_id"], 120)
        finally:
            sub.undeclare()
            close_session(watcher)
        check_success(s, final, s.truth())
        assert changes == [], f"the robot's token changed: {changes}"
        assert "dead-man" not in (s.tmp / "bridge.log").read_text()


def test_clients_connect_past_500_idle_connections_to_the_router(tmp_path):
    """Five hundred TCP connections to the router's TLS port that never start a handshake
    (a cheap way to hold a listener): the router's handshakes run side by side, each given
    up after its timeout, so an operator's ``status`` (a new TLS client) is answered while
    every one of them is still held; the bridge, killed and started again meanwhile (on the
    QUIC port), connects within the harness's restart bound; the task runs to its end."""
    import socket

    def held(c: socket.socket) -> bool:
        c.setblocking(False)
        try:
            return c.recv(1) != b""
        except BlockingIOError:
            return True

    with Stack(tmp_path, n=4, seed=50, secure=True, time_scale=0.05) as s:
        host, port = s.endpoint.removeprefix("tls/").rsplit(":", 1)
        idle = []
        try:
            for _ in range(500):
                idle.append(socket.create_connection((host, int(port)), timeout=5))
            st = operator(s, "operator", "status", timeout=30)
            assert st.returncode == 0, st.stderr
            assert json.loads(st.stdout)["status"]["state"] == "idle", st.stdout
            # Every idle connection is still held open by the router: the operator got in
            # beside them, not after the router gave up on them.
            assert sum(held(c) for c in idle) == len(idle)
            s.kill("bridge")
            s.restart("bridge")  # bounded: the robot's token back within RESTART_S
            task = s.task()
            s.submit(task)
            final = s.wait_done(task["task_id"], 120)
        finally:
            for c in idle:
                c.close()
        check_success(s, final, s.truth())


def test_a_rogue_liveliness_token_is_not_taken_for_the_robot(tmp_path):
    with Stack(tmp_path, n=4, seed=45, secure=True, time_scale=0.05) as s:
        rogue = Rogue(s, role="viewer")
        try:
            s.kill("bridge")  # returns once the robot's token is gone for this harness
            assert not s._alive(s.keys.robot_alive), "the rogue's token passes for the robot"
            task = s.submit_to_no_robot()
            s.restart("bridge")
            final = s.wait_done(task["task_id"], 120)
            check_success(s, final, s.truth())
        finally:
            rogue.close()
        assert rogue.asked == [], f"the rogue was asked: {rogue.asked}"



def peak_rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmHWM for {pid}")


def test_oversized_queries_from_a_viewer_are_dropped_before_the_executor(tmp_path):
    """The review's attack: a viewer's 64 MiB query on ``executor/view`` took the executor to
    1.29 GB and wrote 64 MiB into its wire log. Under the profile a link reassembles no
    message over 1 MiB + 64 KiB and the router drops payloads over 1 MiB: 64 MiB, 8 MiB and
    1 MiB + 16 KiB queries never reach the executor; one of 900 KiB (under every limit,
    and no command) is refused by the executor's decoder and logged as its size and hash.
    Meanwhile the task runs, the executor's memory stays bounded, status is still answered,
    and no wire-log line is larger than a few kilobytes beyond the log's 64 KiB cap."""
    with Stack(tmp_path, n=6, seed=46, secure=True, time_scale=0.2) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 1, 120, "a placement")
        viewer = session_as(s, "viewer")
        try:
            key = s.keys.status_view
            before = peak_rss_kib(s.procs["executor"].pid)
            for size in (64 << 20, 8 << 20, (1 << 20) + (16 << 10)):
                got = [r for r in viewer.get(key, payload=b" " * size, timeout=5)]
                assert not any(r.ok is not None for r in got), f"{size} bytes were answered"
            # From a second viewer: the router's per-client cut of status reads (5 a
            # second) would drop a fourth query this quick from the first.
            second = session_as(s, "viewer")
            try:
                big = second.get(key, payload=b"x" * (900 << 10), timeout=10)
                replies = [json.loads(bytes(r.ok.payload.to_bytes())) for r in big if r.ok]
            finally:
                close_session(second)
            assert replies and not replies[0]["accepted"], replies
            assert "malformed" in replies[0]["reason"], replies[0]["reason"]
            after = peak_rss_kib(s.procs["executor"].pid)
            r = operator(s, "viewer", "status")
            assert r.returncode == 0, r.stderr
        finally:
            close_session(viewer)
        final = s.wait_done(task["task_id"], 180)
        check_success(s, final, s.truth())
    # The executor's peak grew by less than the smallest dropped payload.
    assert after - before < 8 << 10, (before, after)
    lines = (s.tmp / "executor.jsonl").read_text().splitlines()
    assert max(len(line) for line in lines) < 80 << 10
    omitted = [json.loads(line) for line in lines if '"omitted"' in line]
    assert any(e["omitted"]["bytes"] == 900 << 10 for e in omitted), omitted


def test_forged_executor_liveliness_and_heartbeats_do_not_hold_off_the_dead_man(tmp_path):
    """A viewer and an operator declare tokens on the executor's liveliness keys and publish
    heartbeats as the executor while it is killed mid-goal: the router drops them (only the
    executor may), and the bridge's dead-man still cancels the goal within its window."""
    from test_preemption import (
        bridge_watches_executor,
        kill_executor_until_cancelled,
        slow_stack,
        wait_event,
        wait_running,
    )
    from test_preemption import task as slow_task

    with slow_stack(tmp_path, secure=True, speed=0.2) as s:
        bridge_watches_executor(s)
        forgers = [session_as(s, role) for role in ("viewer", "operator")]
        stop = threading.Event()

        def forge(session) -> None:
            token = session.liveliness().declare_token(
                P.Keys.token(s.keys.executor_alive, session))
            seq = 0
            while not stop.is_set():
                seq += 1
                session.put(s.keys.executor_heartbeat, P.encode(
                    {"v": P.VERSION, "seq": seq, "sender": "executor", "period_s": 0.2}))
                stop.wait(0.05)
            token.undeclare()

        threads = [threading.Thread(target=forge, args=(f,), daemon=True) for f in forgers]
        try:
            for t in threads:
                t.start()
            t = slow_task(s)
            s.submit(t)
            wait_event(s, "navigate", "started")
            wait_running(s, "navigate")
            st, took = kill_executor_until_cancelled(s)
        finally:
            stop.set()
            for th in threads:
                th.join(timeout=5)
            for f in forgers:
                close_session(f)
        assert st["last_result"]["outcome"] == {"status": "cancelled"}, st
        assert took < 3.0, f"the dead-man took {took:.2f} s"
        assert "dead-man" in (s.tmp / "bridge.log").read_text()
        log = router_log(s)
        assert f"unauthorized to Put (ingress) on {s.keys.executor_heartbeat}" in log, log
        assert "unauthorized to Liveliness Token (ingress)" in log, log


def test_a_viewer_cannot_write_the_stack_s_topics_nor_query_commands_by_wildcard(tmp_path):
    """A viewer puts and deletes on status, events, results, feedback and plan updates, and
    asks the executor's keys by wildcard (``executor/*``, ``executor/**``, ``comm$*``, even
    ``$*view``, which its own read key matches): the router denies each, nothing of it
    reaches the executor, no wildcard query is answered, and the task runs to its end. A
    viewer (on the QUIC port) and an operator (on the TLS port) flood the robot's own status:
    only the executor may ask it, so none is answered and the router names the denial."""
    with Stack(tmp_path, n=4, seed=47, secure=True, time_scale=0.1) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 1, 120, "a placement")
        viewer = session_as(s, "viewer")
        k = s.keys
        forged = P.encode({"v": P.VERSION, "forged": "by a viewer"})
        topics = (k.status, k.events, k.action_result, k.action_feedback, k.plan_updates)
        prefix = k.operator_command[: -len("command")]
        wildcards = (prefix + "*", prefix + "**", prefix + "comm$*", prefix + "$*view")
        # Each wildcard from a session of its own: the router's per-client cut of status
        # reads runs before its access control and would drop the next one unnamed.
        askers = [session_as(s, "viewer") for _ in wildcards]
        members: list[zenoh.Session] = []
        try:
            for key in topics:
                viewer.put(key, forged)
                viewer.delete(key)
            answered = {w: [r for r in a.get(w, payload=forged, timeout=3) if r.ok]
                        for a, w in zip(askers, wildcards, strict=True)}
            ask = P.encode({"v": P.VERSION, "request_id": "member"})
            members += [session_as(s, "viewer", quic=True), session_as(s, "operator")]
            pending = [m.get(k.robot_status, payload=ask, timeout=3)
                       for m in members for _ in range(50)]
            robot_answered = sum(1 for h in pending for r in h if r.ok)
        finally:
            for v in [viewer, *askers, *members]:
                close_session(v)
        final = s.wait_done(task["task_id"], 180)
        check_success(s, final, s.truth())
        assert all(not a for a in answered.values()), answered
        wire = (s.tmp / "executor.jsonl").read_text()
        assert "by a viewer" not in wire, "a viewer's message reached the executor"
        log = router_log(s)
        for key in topics:
            assert f"unauthorized to Put (ingress) on {key}" in log, (key, log[-2000:])
            assert f"unauthorized to Delete (ingress) on {key}" in log, (key, log[-2000:])
        for w in wildcards:
            assert f"unauthorized to Query (ingress) on {w}" in log, (w, log[-2000:])
        assert robot_answered == 0, f"{robot_answered} of 100 robot status reads answered"
        assert f"unauthorized to Query (ingress) on {k.robot_status}" in log, log[-2000:]


def test_a_status_flood_from_four_viewers_ten_times_leaves_the_task_and_its_record_whole(
        tmp_path):
    """The review's flood, ten times during one task (``flood_attack.py``): four viewer
    sessions in another process ask the executor's status as fast as they can for a second
    each time. The router cuts each client to its status-read rate
    (``config/secure/router.json5``), so the executor sees a few a second whatever they send,
    and its TLS links stay sound under the load (``vendor/zenoh-link-tls``: without that the
    router died in rustls). Every time the operator's own status read during the
    flood is answered within a second; the last time an abort lands within a second; neither
    the executor's nor the robot's liveliness token changes; the bridge's dead-man never
    fires; the router lives; the task's submission is still in the executor's wire log."""
    from flood_attack import run

    r = run(tmp_path, seed=47, rounds=10)
    assert r["reads_lost"] == 0 and r["reads_answered"] == 9, r
    assert r["slowest_answer_s"] < 1.0, r
    assert r["abort_accepted"] and r["abort_s"] < 1.0 and r["final"] == "aborted", r
    assert r["liveliness_changes"] == 0 and not r["dead_man"], r
    assert r["router_exit"] is None, r
    assert r["submission_logged"], r
    # Each of the four clients at most at its cap while flooding, plus one per flood for
    # the cut's phase; and the flood was one.
    cap = 4 * (5.0 * r["flood_s"] + 10)
    assert r["flood_reached_executor"] <= cap, r
    assert r["flood_sent"] > 10 * cap, r
