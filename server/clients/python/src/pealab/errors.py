"""The one exception type of the client: what the server said, with the field it named."""


class PealabError(Exception):
    """A request the server refused, or a server that could not be reached.

    status  -- the HTTP status (400, 404, 409, 503, ...), or None when no answer came
    field   -- the JSON path the server named (``"kp"``, ``"reference.frequency"``), or None
    message -- the server's sentence (its ``"error"``), or what went wrong on the way
    body    -- the whole JSON error body (e.g. a 409's ``"run_id"``), or {}
    """

    def __init__(self, status, message, field=None, body=None, method=None, path=None):
        self.status = status
        self.message = message
        self.field = field
        self.body = body or {}
        self.method = method
        self.path = path
        where = f"{method} {path}: " if method and path else ""
        code = f"{status} " if status is not None else ""
        at = f" [field {field}]" if field else ""
        super().__init__(f"{where}{code}{message}{at}")
