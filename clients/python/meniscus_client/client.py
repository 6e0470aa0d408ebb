"""A standard-library client for the meniscusd HTTP API (/v1).

    from meniscus_client import Client
    c = Client()                                # MENISCUS_URL, MENISCUS_TOKEN from the environment
    job = c.submit("spec.json")                 # a dict: id, state, progress, stage, eta_s, ...
    for ev in c.stream(job["id"]):              # live events, resumed after a dropped connection
        if ev.event == "record":
            print(ev.data["step"], ev.data["saturation"])
    c.result(job["id"], "out.h5")               # HDF5, resumed with Range after an interruption

Every HTTP error raises MeniscusError with the server's problem+json details.
"""

import http.client
import json
import os
import socket
import time
import urllib.error
import urllib.parse
import urllib.request

from .errors import MeniscusError
from .streams import parse_ndjson, parse_sse

DEFAULT_URL = "http://127.0.0.1:8470"
FINAL_STATES = ("succeeded", "failed", "cancelled")


class Client:
    """One server, one token. ``timeout`` applies to ordinary requests; streams use ``stream_timeout``
    (longer than the server's heartbeat interval, so a silent connection means a dead one)."""

    def __init__(self, url=None, token=None, timeout=30.0, stream_timeout=60.0):
        self.url = (url or os.environ.get("MENISCUS_URL") or DEFAULT_URL).rstrip("/")
        self.token = token if token is not None else os.environ.get("MENISCUS_TOKEN") or None
        self.timeout = timeout
        self.stream_timeout = stream_timeout

    # ---- plumbing -------------------------------------------------------------------------------

    def _open(self, method, path, body=None, headers=None, query=None, timeout=None):
        """Sends one request; returns the open response (caller closes) or raises MeniscusError."""
        url = self.url + path
        if query:
            q = {k: v for k, v in query.items() if v is not None}
            if q:
                url += "?" + urllib.parse.urlencode(q, doseq=True)
        hdrs = {"Accept": "application/json"}
        if self.token:
            hdrs["Authorization"] = "Bearer " + self.token
        hdrs.update(headers or {})
        data = None
        if body is not None:
            data = body if isinstance(body, (bytes, bytearray)) else json.dumps(body).encode()
            hdrs.setdefault("Content-Type", "application/json")
        req = urllib.request.Request(url, data=data, headers=hdrs, method=method)
        try:
            return urllib.request.urlopen(req, timeout=timeout or self.timeout)
        except urllib.error.HTTPError as e:
            raw = e.read()
            e.close()
            raise MeniscusError.from_response(e.code, e.reason, raw, url) from None
        except (urllib.error.URLError, OSError) as e:
            reason = getattr(e, "reason", e)
            raise MeniscusError(0, f"cannot reach {self.url}", detail=str(reason), url=url) from None

    def _json(self, method, path, body=None, headers=None, query=None):
        with self._open(method, path, body, headers, query) as r:
            raw = r.read()
            return json.loads(raw) if raw.strip() else None

    # ---- jobs -----------------------------------------------------------------------------------

    def submit(self, spec, idempotency_key=None):
        """Submits a job spec: a dict, a JSON string, or a path to a JSON file. Returns the job object
        (the server answers 201 with Location). A bad spec raises MeniscusError whose ``errors`` list
        the JSON pointer and message of every rejected field."""
        body = _spec_body(spec)
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else None
        return self._json("POST", "/v1/jobs", body, headers)

    def validate(self, spec):
        """Dry run of a submit (``POST /v1/jobs?dry_run=1``): the plan, stability report and lattice the
        job would get, with nothing stored. A spec that a submit would refuse raises MeniscusError."""
        body = _spec_body(spec)
        return self._json("POST", "/v1/jobs", body, query={"dry_run": "1"})

    def status(self, job_id):
        """The job object: state, stage, step, progress (0-1), eta_s, mlups, device, plan, stability."""
        return self._json("GET", f"/v1/jobs/{_q(job_id)}")

    def list(self, state=None, owner=None, cursor=None, limit=None):
        """One page of jobs, newest first: {"jobs": [...], "next_cursor": ...} (``limit`` 1-500)."""
        return self._json("GET", "/v1/jobs", query={"state": state, "owner": owner, "cursor": cursor,
                                                     "limit": limit})

    def jobs(self, state=None, owner=None):
        """Every job, following next_cursor across pages."""
        cursor = None
        while True:
            page = self.list(state=state, owner=owner, cursor=cursor)
            yield from page.get("jobs", page.get("items", []))
            cursor = page.get("next_cursor")
            if not cursor:
                return

    def cancel(self, job_id):
        """Cancels a queued or running job (the data recorded so far are kept); returns the job."""
        return self._json("POST", f"/v1/jobs/{_q(job_id)}/cancel")

    def delete(self, job_id):
        """Removes a finished job's record and files."""
        return self._json("DELETE", f"/v1/jobs/{_q(job_id)}")

    def wait(self, job_id, poll=1.0, timeout=None):
        """Polls until the job reaches a final state; returns the job object."""
        t0 = time.monotonic()
        while True:
            job = self.status(job_id)
            if job.get("state") in FINAL_STATES:
                return job
            if timeout is not None and time.monotonic() - t0 > timeout:
                raise MeniscusError(0, "timeout", detail=f"job {job_id} still {job.get('state')}")
            time.sleep(poll)

    # ---- data -----------------------------------------------------------------------------------

    def series(self, job_id, since=None, fields=None, format="json", max_points=None, wait=None):
        """Recorded time series. JSON (parsed) by default, or CSV text with format="csv".
        ``since`` = a seq (only newer records), ``fields`` = list of names, ``max_points`` thins on the
        server, ``wait`` = seconds to long-poll for new records."""
        if isinstance(fields, (list, tuple)):
            fields = ",".join(fields)
        query = {"since": since, "fields": fields, "format": format, "max_points": max_points, "wait": wait}
        accept = "text/csv" if format == "csv" else "application/json"
        with self._open("GET", f"/v1/jobs/{_q(job_id)}/series", headers={"Accept": accept}, query=query,
                        timeout=self.timeout + (wait or 0)) as r:
            raw = r.read()
        return raw.decode() if format == "csv" else json.loads(raw)

    def stream(self, job_id, last_event_id=None, ndjson=False, reconnect=True, retries=20):
        """Yields live Events (event, id, data) of a job until it reaches a final state.

        SSE by default (``ndjson=True`` for the NDJSON form). Event ids are record numbers (seq); when
        the connection drops, it reconnects with ``Last-Event-ID`` set to the last id seen, so no record
        is lost or repeated. The server opens with a ``state`` event (the job object), then sends
        ``record``, ``stage`` (end-of-stage values), ``progress`` and ``state`` events, and closes the
        stream once a finished job has sent everything; the generator ends there. Heartbeats are dropped.
        """
        last = None if last_event_id is None else str(last_event_id)
        failures = 0
        accept = "application/x-ndjson" if ndjson else "text/event-stream"
        while True:
            headers = {"Accept": accept}
            if last is not None:
                headers["Last-Event-ID"] = last
            query = {"since": int(last) + 1} if last is not None and last.isdigit() else None
            try:
                resp = self._open("GET", f"/v1/jobs/{_q(job_id)}/events", headers=headers, query=query,
                                  timeout=self.stream_timeout)
            except MeniscusError as e:
                if e.status or not reconnect or failures >= retries:
                    raise
                failures += 1
                time.sleep(min(5.0, 0.2 * 2 ** failures))
                continue
            clean_end = False
            try:
                with resp:
                    parse = parse_ndjson if ndjson else parse_sse
                    for ev in parse(_lines(resp)):
                        failures = 0
                        if ev.event == "heartbeat":
                            continue
                        if ev.id is not None:
                            if ev.event == "record" and last is not None and _newer(last, ev.id) is False:
                                continue  # a server that replays: drop records already seen
                            last = ev.id
                        yield ev
                clean_end = True  # the chunked body ended properly: the server closed the stream
            except (OSError, http.client.HTTPException, socket.timeout):
                pass  # cut or silent connection (a cut chunked body raises IncompleteRead): resume
            if not reconnect:
                return
            # a clean end means the job is over, unless the daemon was stopping: ask before resuming
            if clean_end and self._finished(job_id):
                return
            failures += 1
            if failures > retries:
                raise MeniscusError(0, "stream lost", detail=f"gave up after {retries} reconnects")
            time.sleep(min(5.0, 0.2 * 2 ** failures))

    def _finished(self, job_id):
        """Whether the job is over; False while the server cannot be reached (it may be restarting)."""
        try:
            return self.status(job_id).get("state") in FINAL_STATES
        except MeniscusError as e:
            if e.status:
                raise
            return False

    def result(self, job_id, path=None, chunk=1 << 20, progress=None):
        """Downloads the HDF5 results file to ``path`` (default ``<id>.h5``); returns the path.
        Bytes go to ``path + ".part"`` first; an interrupted download is resumed from there with a
        Range request, and the file is renamed into place once complete. ``progress(done, total)`` is
        called after each chunk when given."""
        path = path or f"{job_id}.h5"
        part = path + ".part"
        have = os.path.getsize(part) if os.path.exists(part) else 0
        headers = {"Accept": "application/x-hdf5, application/octet-stream"}
        if have:
            headers["Range"] = f"bytes={have}-"
        try:
            resp = self._open("GET", f"/v1/jobs/{_q(job_id)}/result", headers=headers)
        except MeniscusError as e:
            if e.status == 416 and have:  # the .part already holds the whole file
                os.replace(part, path)
                return path
            raise
        with resp:
            if resp.status == 206:
                mode = "ab"
                total = _range_total(resp.headers.get("Content-Range"))
            else:  # 200: the server sent the whole file, start over
                mode, have = "wb", 0
                total = _int(resp.headers.get("Content-Length"))
            with open(part, mode) as f:
                while True:
                    buf = resp.read(chunk)
                    if not buf:
                        break
                    f.write(buf)
                    have += len(buf)
                    if progress:
                        progress(have, total)
        if total is not None and have < total:
            raise MeniscusError(0, "download incomplete", detail=f"{have} of {total} bytes; run again to resume")
        os.replace(part, path)
        return path

    # ---- server ---------------------------------------------------------------------------------

    def scenes(self):
        """The preset specs the server offers."""
        return self._json("GET", "/v1/scenes")

    def schema(self):
        """The job-spec JSON schema."""
        return self._json("GET", "/v1/schema")

    def devices(self):
        return self._json("GET", "/v1/devices")

    def health(self):
        with self._open("GET", "/healthz") as r:
            return r.read().decode()


def _spec_body(spec):
    """The request body for a job spec given as a dict, JSON text or bytes, or a path to a JSON file."""
    if isinstance(spec, dict):
        return json.dumps(spec).encode()
    if isinstance(spec, (bytes, bytearray)):
        return bytes(spec)
    if isinstance(spec, str) and spec.lstrip().startswith("{"):
        return spec.encode()
    with open(spec, "rb") as f:
        return f.read()


def _q(job_id):
    return urllib.parse.quote(str(job_id), safe="")


def _lines(resp):
    """Lines of a streaming response as they arrive (readline does not wait for a full buffer)."""
    while True:
        line = resp.readline()
        if not line:
            return
        yield line


def _newer(last, ident):
    """True when ``ident`` comes after ``last`` (numeric ids), None when they are not comparable."""
    try:
        return int(ident) > int(last)
    except ValueError:
        return None


def _int(text):
    try:
        return int(text)
    except (TypeError, ValueError):
        return None


def _range_total(content_range):
    """The total size from 'bytes 100-199/200'."""
    if content_range and "/" in content_range:
        return _int(content_range.rsplit("/", 1)[1])
    return None
