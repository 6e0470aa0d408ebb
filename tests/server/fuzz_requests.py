"""Throws malformed and hostile HTTP requests at a running meniscusd (raw sockets) and checks it keeps serving.

usage: fuzz_requests.py PORT [N]"""
import random
import socket
import sys
import time

port = int(sys.argv[1])
n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
rng = random.Random(1234)

paths = ["/", "/healthz", "/v1/jobs", "/v1/jobs/0123456789abcdef", "/v1/jobs/%00", "/v1/jobs/../../etc/passwd",
         "/static/%2e%2e/%2e%2e/x", "/v1/jobs/" + "a" * 5000, "/v1/jobs?state=" + "q," * 300,
         "/v1/jobs?limit=99999999999999999999", "/v1/jobs?cursor=" + "9" * 40 + "_" + "f" * 16,
         "/v1/jobs/x/series?since=1e99&max_points=-1&wait=nan", "/v1/jobs/x/series?fields=" + ",".join(["seq"] * 100),
         "/v1/jobs/x/events?since=-5", "/v1/scenes/..", "/v1/scenes/%2fetc%2fpasswd", "//v1//jobs", "/v1/jobs/",
         "/metrics?x=%zz", "/v1/jobs?" + "&".join(f"k{i}=v" for i in range(500))]
methods = ["GET", "POST", "DELETE", "PUT", "HEAD", "OPTIONS", "PATCH", "BREW", "G\x00T", ""]
headers = ["Content-Length: -1", "Content-Length: 99999999999999999999", "Content-Length: abc",
           "Transfer-Encoding: chunked", "Transfer-Encoding: gzip, chunked", "Authorization: Bearer " + "x" * 9000,
           "Authorization: Bearer", "Authorization:", "Range: bytes=-", "Range: bytes=5-1", "Range: bytes=0-0,1-1",
           "Last-Event-ID: 99999999999999999999999", "Last-Event-ID: -7", "Idempotency-Key: " + "k" * 300,
           "Idempotency-Key: \x01", "Accept: application/x-ndjson", "X: " + "y" * 70000, "\x00: \x00"]
bodies = [b"", b"{", b'{"a":' * 200, b"\x00\xff" * 50, b'{"name": "\\ud800"}', b"[]" * 1000,
          b'{"scene": {"domain": {"size": [1e999, 1, 1]}}}', b"1e3", b'{"a": 1, "a": 2}']


def one():
    m = rng.choice(methods)
    p = rng.choice(paths)
    hs = rng.sample(headers, rng.randint(0, 3))
    body = rng.choice(bodies)
    if not any(h.startswith(("Content-Length", "Transfer-Encoding")) for h in hs) and body:
        hs.append(f"Content-Length: {len(body)}")
    if rng.random() < 0.1:
        body = body[: len(body) // 2]  # shorter than announced
    req = f"{m} {p} HTTP/1.{rng.choice('01')}\r\nHost: x\r\n" + "".join(h + "\r\n" for h in hs) + "\r\n"
    if rng.random() < 0.05:
        req = req.replace("\r\n", "\n")
    t0 = time.monotonic()
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.settimeout(0.3)  # kept-alive or incomplete requests: do not wait for the server to give up
    try:
        s.sendall(req.encode("latin-1", "replace") + body)
        s.shutdown(socket.SHUT_WR)
        while s.recv(65536):
            pass
    except OSError:
        pass
    finally:
        s.close()
    return req, len(body), time.monotonic() - t0


slow = 0
for _ in range(n):
    req, blen, dt = one()
    if dt > 2.0:
        slow += 1
        print(f"slow ({dt:.1f} s): {req[:120]!r} + {blen} body bytes", file=sys.stderr)


def healthz():
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        s.sendall(b"GET /healthz HTTP/1.0\r\n\r\n")
        reply = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                return reply
            reply += chunk
    finally:
        s.close()


# The hostile connections may still count against the per-IP connection limit for a moment (the daemon
# closes any beyond --per-ip-connections at once unanswered, which is the defence working): a loaded
# machine can take a few seconds to drain them, so the daemon is given 15 s to answer again.
reply, attempts, t_end = b"", 0, time.monotonic() + 15.0
while True:
    attempts += 1
    try:
        reply = healthz()
    except OSError as e:
        reply = repr(e).encode()
    if reply.startswith(b"HTTP/1.") or time.monotonic() > t_end:
        break  # an answer, or out of time (an empty reply or a reset: refused at the limit, try again)
    time.sleep(0.5)
ok = reply.startswith(b"HTTP/1.") and b" 200 " in reply.split(b"\r\n", 1)[0]
print(f"{n} hostile requests; healthz afterwards: {'200' if ok else reply[:80]!r} (attempt {attempts})")
sys.exit(0 if ok else 1)
