"""The contract between the server and its OpenAPI document.

Every answer the integration tests receive (harness.Server.request) is checked against the
document the same server serves at GET /api/openapi.json: the operation its method and path
match, the answer its status names, the media type, and the JSON body against the answer's
schema. Objects are read strictly: a field the document does not list is an error, so the
document cannot fall behind the server. Schemas are checked with `jsonschema` (Debian's
python3-jsonschema), as JSON Schema draft 4 after OpenAPI 3.0's `nullable` is spelled as a type.
"""
import atexit
import copy
import re
import sys

try:
    import jsonschema
except ImportError as e:  # pragma: no cover - a missing package is a setup error, said plainly
    raise ImportError("the contract check needs python3-jsonschema (docker/install-deps.sh installs it)") from e

checked = {"answers": 0, "bodies": 0}


@atexit.register
def _summary():
    if checked["answers"]:
        print(f"contract: {checked['answers']} answers ({checked['bodies']} JSON bodies) checked against the OpenAPI document",
              file=sys.stderr)


class ContractError(AssertionError):
    pass


def _strict(node, components, seen=()):
    """The schema with every $ref inlined, `nullable` spelled as a JSON Schema type, and objects
    that list their properties closed to others."""
    if isinstance(node, list):
        return [_strict(x, components, seen) for x in node]
    if not isinstance(node, dict):
        return node
    if "$ref" in node:
        name = node["$ref"].rsplit("/", 1)[-1]
        if name in seen:  # a recursive schema: stop here, accept anything below
            return {}
        return _strict(components[name], components, seen + (name,))
    out = {}
    for k, v in node.items():
        if k == "properties":  # a map of names: every name is a field, whatever it is called
            out[k] = {name: _strict(s, components, seen) for name, s in v.items()}
        elif k not in ("nullable", "description", "example", "format", "discriminator"):
            out[k] = _strict(v, components, seen)
    if node.get("nullable"):
        t = out.get("type")
        if isinstance(t, str):
            out["type"] = [t, "null"]
        if "enum" in out and None not in out["enum"]:
            out["enum"] = out["enum"] + [None]
        for key in ("oneOf", "anyOf"):
            if key in out:
                out[key] = out[key] + [{"type": "null"}]
    if "allOf" in out and all(isinstance(m, dict) and m.get("type", "object") == "object" for m in out["allOf"]):
        # allOf of objects (RunDetail = RunSummary + more): one object with all their fields, so
        # closing it to others does not close each part to the other's fields.
        merged = {"type": "object", "properties": {}}
        for m in out.pop("allOf"):
            merged["properties"].update(m.get("properties", {}))
            merged.setdefault("required", [])
            merged["required"] += [r for r in m.get("required", []) if r not in merged["required"]]
            if m.get("type") == ["object", "null"] or "null" in (m.get("type") or []):
                merged["type"] = ["object", "null"]
        if not merged["required"]:
            del merged["required"]
        if node.get("nullable"):
            merged["type"] = ["object", "null"]
        merged.update({k: v for k, v in out.items() if k not in merged})
        out = merged
    if "properties" in out and "additionalProperties" not in out:
        out["additionalProperties"] = False
    return out


class Contract:
    def __init__(self, doc):
        self.doc = doc
        self.components = doc.get("components", {}).get("schemas", {})
        self.ops = []
        for path, item in doc["paths"].items():
            rx = re.compile("^" + re.sub(r"\\\{[^}]*\\\}", "[^/]+", re.escape(path)) + "$")
            for method, op in item.items():
                if method in ("parameters", "summary", "description"):
                    continue
                self.ops.append((method.upper(), rx, path, op))
        # A literal segment wins over a placeholder, as in the server's router.
        self.ops.sort(key=lambda o: o[2].count("{"))
        self.validators = {}

    def _validator(self, key, schema):
        v = self.validators.get(key)
        if v is None:
            v = jsonschema.Draft4Validator(_strict(copy.deepcopy(schema), self.components))
            self.validators[key] = v
        return v

    def check(self, method, target, status, content_type, body):
        path = target.split("?", 1)[0]
        if not path.startswith("/api/"):
            return
        matched = [o for o in self.ops if o[1].match(path)]
        if not matched:
            if status == 404:  # no such route: the router's 404 is not an operation's answer
                return
            raise ContractError(f"{method} {path} answered {status}, but the document has no such path")
        ops = [o for o in matched if o[0] == method]
        if not ops:
            if status in (404, 405, 421):  # no such method on this path (or a Host refused first)
                return
            raise ContractError(f"{method} {path} answered {status}, but the document has no {method} there")
        _, _, pattern, op = ops[0]
        answers = op.get("responses", {})
        answer = answers.get(str(status)) or answers.get("default")
        checked["answers"] += 1
        if answer is None:
            raise ContractError(f"{method} {pattern} ({op.get('operationId')}) answered {status}, which the document "
                                f"does not list (it lists {sorted(answers)}); body: {str(body)[:300]}")
        media = (content_type or "").split(";", 1)[0].strip().lower()
        content = answer.get("content", {})
        if not content or not body:
            return
        if media not in content:
            raise ContractError(f"{method} {pattern} {status}: answered {media}, the document says {sorted(content)}")
        schema = content[media].get("schema")
        if schema is None or media != "application/json":
            return
        checked["bodies"] += 1
        v = self._validator((pattern, method, status), schema)
        errors = sorted(v.iter_errors(body), key=lambda e: list(e.absolute_path))
        if errors:
            lines = [f"  at /{'/'.join(str(p) for p in e.absolute_path)}: {e.message[:300]}" for e in errors[:8]]
            raise ContractError(f"{method} {pattern} ({op.get('operationId')}) {status}: the body does not match the "
                                f"document:\n" + "\n".join(lines))
