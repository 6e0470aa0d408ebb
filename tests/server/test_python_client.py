"""The Python client, its command line and the curl scripts against a real meniscusd (label server).

Starts meniscusd on a free loopback port with a temporary data directory and a token, then: a request
without the token is refused with problem+json; tiny.json is submitted, streamed over SSE until it ends
(records in order), streamed again as NDJSON, resumed after a given event id and through a proxy that
cuts the connection mid-stream (every record once, in order), read as series (JSON and
CSV), downloaded (whole, then resumed from a partial file) and plotted; a bad spec raises MeniscusError
naming the field by JSON pointer; a longer job is cancelled; a finished job is deleted; the CLI's
`submit --watch` and the curl scripts run end to end. Run with /usr/bin/python3 (h5py for the result).
"""

import copy
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.environ.get("MSC_SOURCE_DIR") or os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(SRC, "clients", "python"))
sys.path.insert(0, HERE)

from clients_daemon import Daemon, find_daemon  # noqa: E402
from cutting_proxy import CuttingProxy  # noqa: E402
from meniscus_client import Client, MeniscusError  # noqa: E402

SPEC_PATH = os.path.join(HERE, "specs", "tiny.json")
with open(SPEC_PATH) as _f:
    TINY = json.load(_f)
FINAL = ("succeeded", "failed", "cancelled")


def slow_spec():
    """tiny.json made long enough to cancel while it runs."""
    s = copy.deepcopy(TINY)
    s["name"] = "tiny-slow"
    s["protocol"].insert(0, {"stage": "run", "steps": 100000000})
    # a fixed run this long at R < 10 cells is refused with the standard interface force (docs/stability.md
    # Owed 14: its growing mode); the link force has none
    s.setdefault("numerics", {})["interface_force"] = "link"
    return s


def check(cond, what):
    if not cond:
        raise AssertionError(what)


class Suite:
    def __init__(self, d, tmp):
        self.d = d
        self.tmp = tmp
        self.c = Client(d.url, d.token, timeout=30, stream_timeout=30)
        self.job = None
        self.records = []

    def test_401_without_token(self):
        try:
            Client(self.d.url, token="").list()
        except MeniscusError as e:
            check(e.status == 401, f"expected 401, got {e.status}")
            check(e.title, "401 without a problem+json title")
            return
        raise AssertionError("listing without a token succeeded")

    def test_submit(self):
        report = self.c.validate(SPEC_PATH)
        check(report.get("dry_run") is True and "id" not in report, f"validate made a job: {report}")
        check(report["cells"] > 0 and "plan" in report, f"validate lacks the plan: {report}")
        job = self.c.submit(SPEC_PATH, idempotency_key="clients-tiny-1")
        for key in ("id", "state", "owner", "created_at"):
            check(key in job, f"job object lacks {key}: {job}")
        check(job["state"] in ("queued", "running", "succeeded"), f"fresh job is {job['state']}")
        again = self.c.submit(SPEC_PATH, idempotency_key="clients-tiny-1")
        check(again["id"] == job["id"], "a retried submit with the same Idempotency-Key made a new job")
        self.job = job
        listed = [j["id"] for j in self.c.jobs()]
        check(job["id"] in listed, "the new job is not listed")

    def test_stream_sse(self):
        kinds = {}
        last_state = None
        for ev in self.c.stream(self.job["id"]):
            kinds[ev.event] = kinds.get(ev.event, 0) + 1
            if ev.event == "record":
                self.records.append(ev.data)
            if ev.event == "state":
                last_state = ev.data.get("state")
        print(f"    SSE events: {kinds}")
        check(self.records, "no record events")
        seqs = [r["seq"] for r in self.records]
        check(seqs == sorted(seqs) and len(set(seqs)) == len(seqs), f"records out of order or repeated: {seqs}")
        for key in ("step", "saturation", "suction"):
            check(key in self.records[0], f"record lacks {key}: {self.records[0]}")
        job = self.c.status(self.job["id"])
        check(job["state"] == "succeeded", f"tiny job ended {job['state']}: {job.get('error')}")
        check(last_state in (None, "succeeded"), f"last state event {last_state}")
        check(abs(float(job.get("progress", 0)) - 1.0) < 1e-9, f"finished job progress {job.get('progress')}")

    def test_stream_ndjson_and_resume(self):
        recs = [ev.data for ev in self.c.stream(self.job["id"], ndjson=True) if ev.event == "record"]
        check([r["seq"] for r in recs] == [r["seq"] for r in self.records], "NDJSON records differ from SSE records")
        mid = self.records[len(self.records) // 2]["seq"]
        after = [ev.data["seq"] for ev in self.c.stream(self.job["id"], last_event_id=mid) if ev.event == "record"]
        want = [r["seq"] for r in self.records if r["seq"] > mid]
        check(after == want, f"resume after {mid}: got {after[:5]}..., want {want[:5]}...")

    def test_stream_survives_cuts(self):
        want = [r["seq"] for r in self.records]
        for ndjson in (False, True):
            with CuttingProxy(self.d.port, after_bytes=2500, cuts=2) as proxy:
                c = Client(proxy.url, self.d.token, stream_timeout=10)
                got = [ev.data["seq"] for ev in c.stream(self.job["id"], ndjson=ndjson) if ev.event == "record"]
            kind = "NDJSON" if ndjson else "SSE"
            check(proxy.cut == 2, f"{kind}: the proxy cut {proxy.cut} connections, not 2")
            check(got == want, f"{kind} after two cuts: {len(got)} records {got[:6]}..., want {len(want)}")

    def test_series(self):
        body = self.c.series(self.job["id"])
        check(body, "empty series")
        csv = self.c.series(self.job["id"], fields=["step", "saturation"], format="csv")
        lines = [ln for ln in csv.splitlines() if ln.strip()]
        check(len(lines) >= 2 and "saturation" in lines[0], f"CSV series: {lines[:2]}")
        thin = self.c.series(self.job["id"], max_points=3)
        check(len(json.dumps(thin)) <= len(json.dumps(body)), "max_points did not thin")

    def test_result_and_resume(self):
        path = os.path.join(self.tmp, "tiny.h5")
        self.c.result(self.job["id"], path)
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            whole = f.read()
        check(whole[:8] == b"\x89HDF\r\n\x1a\n", "the result is not an HDF5 file")
        resumed = os.path.join(self.tmp, "resumed.h5")
        with open(resumed + ".part", "wb") as f:
            f.write(whole[: size // 3])
        self.c.result(self.job["id"], resumed)
        with open(resumed, "rb") as f:
            check(f.read() == whole, "the resumed download differs from the whole file")
        try:
            import h5py
        except ImportError:
            print("    (no h5py: not opening the file)")
            return
        with h5py.File(path, "r") as f:
            check("series/saturation" in f, f"no /series/saturation in {list(f)}")
            n = len(f["series/saturation"])
            check(n >= len(self.records), f"{n} rows in the file, {len(self.records)} records streamed")

    def test_plot(self):
        try:
            from meniscus_client.plot import plot_result
        except ImportError as e:
            print(f"    (no plotting stack: {e})")
            return
        made, skipped = plot_result(os.path.join(self.tmp, "tiny.h5"), os.path.join(self.tmp, "figs"))
        print(f"    figures: {[os.path.basename(m) for m in made]}; skipped: {skipped}")
        check(made, "no figure from the real result")
        build = os.environ.get("MSC_BUILD_DIR")
        if build:
            dest = os.path.join(build, "artifacts", "plot-tiny")
            shutil.rmtree(dest, ignore_errors=True)  # no stale figure from an earlier run
            os.makedirs(dest)
            for m in made:
                with open(m, "rb") as a, open(os.path.join(dest, os.path.basename(m)), "wb") as b:
                    b.write(a.read())

    def test_bad_spec(self):
        bad = copy.deepcopy(TINY)
        bad["scene"]["grains"][1]["radius"] = -1.0
        bad["scene"]["grainz"] = []
        try:
            self.c.submit(bad)
        except MeniscusError as e:
            print(f"    {e}".replace("\n", "\n    "))
            check(e.status in (400, 422), f"bad spec answered {e.status}")
            check(isinstance(e.body, dict) and e.body.get("title"), "no problem+json body")
            check("/scene/grainz" in e.pointers or "/scene/grains/1/radius" in e.pointers,
                  f"no pointer to the bad field: {e.pointers}")
            return
        raise AssertionError("a bad spec was accepted")

    def test_cancel(self):
        job = self.c.submit(slow_spec())
        deadline = time.monotonic() + 60
        while self.c.status(job["id"])["state"] == "queued" and time.monotonic() < deadline:
            time.sleep(0.2)
        self.c.cancel(job["id"])
        final = self.c.wait(job["id"], poll=0.3, timeout=60)
        check(final["state"] == "cancelled", f"cancelled job is {final['state']}")

    def test_delete(self):
        self.c.delete(self.job["id"])
        try:
            self.c.status(self.job["id"])
        except MeniscusError as e:
            check(e.status == 404, f"deleted job answered {e.status}")
            return
        raise AssertionError("a deleted job is still there")

    def test_cli_submit_watch(self):
        out = os.path.join(self.tmp, "cli.h5")
        env = dict(os.environ, PYTHONPATH=os.path.join(SRC, "clients", "python"), MENISCUS_URL=self.d.url,
                   MENISCUS_TOKEN=self.d.token)
        r = subprocess.run([sys.executable, "-m", "meniscus_client", "submit", SPEC_PATH, "--watch", "-o", out],
                           capture_output=True, text=True, env=env, timeout=300)
        print("    " + r.stderr.strip().replace("\n", "\n    "))
        check(r.returncode == 0, f"submit --watch exited {r.returncode}")
        check(r.stdout.strip().splitlines()[-1] == out, f"submit --watch did not end with the path: {r.stdout!r}")
        check("%" in r.stderr and "ETA" in r.stderr, "no progress line")
        check(os.path.getsize(out) > 0, "empty result from the CLI")

    def test_curl_scripts(self):
        cdir = os.path.join(SRC, "clients", "curl")
        env = dict(os.environ, MENISCUS_URL=self.d.url, MENISCUS_TOKEN=self.d.token)
        run = lambda *a: subprocess.run(["bash", os.path.join(cdir, a[0]), *a[1:]], capture_output=True,  # noqa: E731
                                        text=True, env=env, timeout=120)
        r = run("submit.sh", SPEC_PATH)
        check(r.returncode == 0, f"submit.sh: {r.stderr}")
        jid = json.loads(r.stdout)["id"]
        r = run("watch.sh", jid)
        lines = [json.loads(ln) for ln in r.stdout.splitlines() if ln.strip()]
        check(r.returncode == 0 and lines, f"watch.sh gave {len(lines)} lines: {r.stderr}")
        check(json.loads(run("status.sh", jid).stdout)["state"] in FINAL, "status.sh")
        check(jid in run("list.sh").stdout, "list.sh does not list the job")
        out = os.path.join(self.tmp, "curl.h5")
        r = run("result.sh", jid, out)
        check(r.returncode == 0 and os.path.getsize(out) > 0, f"result.sh: {r.stderr}")
        bad = os.path.join(self.tmp, "bad.json")
        with open(bad, "w") as f:
            json.dump({**TINY, "colour": "blue"}, f)
        r = run("submit.sh", bad)
        check(r.returncode != 0 and "/colour" in r.stdout + r.stderr, f"submit.sh of a bad spec: {r.stdout} {r.stderr}")


def main():
    if not find_daemon():
        print("FAIL: meniscusd is not built (set MSC_BUILD_DIR or build it into build*/)")
        return 1
    order = ["test_401_without_token", "test_submit", "test_stream_sse", "test_stream_ndjson_and_resume",
             "test_stream_survives_cuts",
             "test_series", "test_result_and_resume", "test_plot", "test_bad_spec", "test_cancel",
             "test_cli_submit_watch", "test_curl_scripts", "test_delete"]
    only = sys.argv[1:]
    failed = []
    with tempfile.TemporaryDirectory() as tmp, Daemon() as d:
        suite = Suite(d, tmp)
        for name in order:
            if only and name not in only and name not in ("test_submit", "test_stream_sse"):
                continue
            t0 = time.monotonic()
            try:
                getattr(suite, name)()
                print(f"PASS {name} ({time.monotonic() - t0:.1f} s)", flush=True)
            except Exception as e:  # report every failure, keep going
                failed.append(name)
                print(f"FAIL {name}: {e}", flush=True)
                if not isinstance(e, AssertionError):
                    traceback.print_exc()
                if name in ("test_submit", "test_stream_sse"):
                    break  # the rest needs a finished job
        if failed:
            print("---- meniscusd log (tail) ----\n" + d.log())
    print(f"{len(failed)} failed: {failed}" if failed else "all passed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
