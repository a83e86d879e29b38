"""schemathesis hooks of tests/contract/run (loaded through SCHEMATHESIS_HOOKS).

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

import schemathesis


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
