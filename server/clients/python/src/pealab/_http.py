"""JSON over HTTP with the standard library: token header, error bodies kept, 503 retried."""
import json
import socket
import time
import urllib.error
import urllib.parse
import urllib.request

from .errors import PealabError

# A 503 (queue full, two large answers being built, work pools full) carries Retry-After: wait
# that long and try again, a bounded number of times, so a script does not die on a busy server.
RETRIES_503 = 5


class Transport:
    def __init__(self, url, token=None, timeout=60.0):
        parsed = urllib.parse.urlparse(url)
        if parsed.scheme not in ("http", "https") or not parsed.netloc:
            raise ValueError(f"url: expected http://HOST:PORT, got {url!r}")
        self.base = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def url(self, path, query=None):
        q = {k: v for k, v in (query or {}).items() if v is not None}
        return self.base + path + ("?" + urllib.parse.urlencode(q, safe=",") if q else "")

    def raw(self, method, path, body=None, query=None, accept_json=True):
        """The answer's bytes and headers; raises PealabError for any status >= 400."""
        data = None
        headers = {"Accept": "application/json" if accept_json else "*/*"}
        if body is not None:
            data = json.dumps(body, allow_nan=False).encode()
            headers["Content-Type"] = "application/json"
        elif method in ("POST", "PATCH", "PUT"):
            data = b""
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        url = self.url(path, query)
        for attempt in range(RETRIES_503 + 1):
            req = urllib.request.Request(url, data=data, method=method, headers=headers)
            try:
                with urllib.request.urlopen(req, timeout=self.timeout) as res:
                    return res.read(), res.headers
            except urllib.error.HTTPError as e:
                payload = e.read()
                retry = e.headers.get("Retry-After")
                if e.code == 503 and retry is not None and attempt < RETRIES_503:
                    time.sleep(min(max(float(retry), 0.1), 10.0) if _is_number(retry) else 1.0)
                    continue
                raise _error(e.code, payload, method, path) from None
            except (urllib.error.URLError, socket.timeout, ConnectionError) as e:
                reason = getattr(e, "reason", e)
                raise PealabError(None, f"cannot reach {self.base}: {reason}", method=method, path=path) from None

    def json(self, method, path, body=None, query=None):
        payload, _ = self.raw(method, path, body, query)
        if not payload:
            return None
        try:
            return json.loads(payload)
        except ValueError:
            raise PealabError(None, f"the answer is not JSON: {payload[:200]!r}", method=method, path=path) from None


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def _error(status, payload, method, path):
    try:
        body = json.loads(payload) if payload else {}
    except ValueError:
        body = {}
    if not isinstance(body, dict):
        body = {"error": str(body)}
    message = body.get("error") or (payload.decode("utf-8", "replace").strip()[:300] if payload else "") or f"HTTP {status}"
    return PealabError(status, message, body.get("field"), body, method, path)
