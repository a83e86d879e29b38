"""schemathesis hooks of tests/contract/run (loaded through SCHEMATHESIS_HOOKS).

A body for POST /inputs. Its schema is "bytes", and almost every string of
bytes is not a closed triangle mesh, which the server refuses (422
invalid_input): the stateful phase would then never get an input to read,
download and delete. So a positive case of POST /inputs sends a small valid
mesh (a binary STL cube, 12 triangles); negative cases keep their generated
garbage, which must get a 4xx, never a 500.

One extra check. tests/contract/schemathesis.toml lets POST /jobs answer 422
to a schema-valid job, because some rules of a job cannot be written in a JSON
Schema (cross-field rules, the size estimate against the server's limits).
That exception must not hide a disagreement between the document and the
validator, so the server marks every refusal with `error.constraint`:
"schema" when a rule the job schema states was broken, "semantic" for a
cross-field rule, "limit" for a size limit. A job generated to match the
schema and refused with `constraint: "schema"` means the schema and the
validator disagree: a failure.
"""

import json
import struct

import schemathesis


def cube_stl(side: float) -> bytes:
    """A closed, outward-oriented cube as a binary STL (684 bytes)."""
    faces = [
        ((0, 0, 0), (0, 1, 0), (1, 1, 0)), ((0, 0, 0), (1, 1, 0), (1, 0, 0)),
        ((0, 0, 1), (1, 0, 1), (1, 1, 1)), ((0, 0, 1), (1, 1, 1), (0, 1, 1)),
        ((0, 0, 0), (1, 0, 0), (1, 0, 1)), ((0, 0, 0), (1, 0, 1), (0, 0, 1)),
        ((0, 1, 0), (0, 1, 1), (1, 1, 1)), ((0, 1, 0), (1, 1, 1), (1, 1, 0)),
        ((0, 0, 0), (0, 0, 1), (0, 1, 1)), ((0, 0, 0), (0, 1, 1), (0, 1, 0)),
        ((1, 0, 0), (1, 1, 0), (1, 1, 1)), ((1, 0, 0), (1, 1, 1), (1, 0, 1)),
    ]
    out = bytearray(80) + struct.pack("<I", len(faces))
    for face in faces:
        out += struct.pack("<3f", 0, 0, 0)
        for v in face:
            out += struct.pack("<3f", *(side * c for c in v))
        out += b"\0\0"
    return bytes(out)


CUBE = cube_stl(4.0)


@schemathesis.hook
def map_case(ctx, case):
    """A positive POST /inputs uploads a valid mesh (see the module's doc)."""
    if case.method.upper() != "POST" or case.operation.path != "/inputs":
        return case
    meta = case.meta
    if meta is not None and not meta.generation.mode.is_positive:
        return case
    case.body = CUBE
    return case


@schemathesis.check
def schema_valid_jobs_not_refused_for_schema_reasons(ctx, response, case):
    """A positive-mode POST /jobs must not be refused with error.constraint "schema"."""
    if case.method.upper() != "POST" or case.operation.path != "/jobs":
        return None
    if response.status_code != 422:
        return None
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive:
        return None
    try:
        error = json.loads(response.content)["error"]
    except (ValueError, KeyError, TypeError):
        # The response's shape is response_schema_conformance's business.
        return None
    if not isinstance(error, dict) or error.get("constraint") != "schema":
        return None
    raise AssertionError(
        "The job was generated to match the document's job schema, but the server "
        'refused it with error.constraint = "schema": the schema and the validator '
        f"disagree on `{error.get('field')}`.\n"
        f"Server message: {error.get('message')}"
    )
