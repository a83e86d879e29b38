"""Drive the server through a client GENERATED from api/openapi.json.

Run by tests/contract/run, after openapi-python-client generated the package
`msm_client` from the committed document and put it on PYTHONPATH:

    python tests/contract/client_test.py --base http://127.0.0.1:PORT \
        --document api/openapi.json --job api/examples/bar-s18.json

The server's bearer token is read from MSM_TOKEN. Every request goes through the generated endpoint functions, with the
generated models for the job, the accepted answer, the job view and the error:
submit -> read -> events (server-sent events, to the end of the stream) ->
result, then one refusal. Each endpoint's generated module is found the way
the generator names it (from the document's operationId, or from the method
and path when there is none), so the test follows the document, not a guess.
Exits nonzero, naming the check, on the first one that fails.
"""

import argparse
import copy
import importlib
import inspect
import json
import os
import pkgutil
import sys
import typing

import httpx
from openapi_python_client.parser.openapi import generate_operation_id
from openapi_python_client.schema.untrusted_string import UntrustedString
from openapi_python_client.strings import PythonIdentifier

import msm_client
import msm_client.api

CHECKED = []


def check(condition, what, detail=""):
    if not condition:
        sys.exit(f"client test FAILED: {what}" + (f"\n  {detail}" if detail else ""))
    CHECKED.append(what)


def endpoint_module(document, method, path):
    """The generated module of `method path`, as openapi-python-client names it."""
    operation = document["paths"].get(path, {}).get(method)
    check(operation is not None, f"the document has {method.upper()} {path}")
    if operation.get("operationId"):
        name = PythonIdentifier(operation["operationId"], prefix="field_")
    else:
        name = generate_operation_id(path=UntrustedString(path), method=method, prefix="field_")
    for tag in pkgutil.iter_modules(msm_client.api.__path__):
        try:
            return importlib.import_module(f"msm_client.api.{tag.name}.{name}")
        except ModuleNotFoundError:
            continue
    sys.exit(f"client test FAILED: no generated module `{name}` for {method.upper()} {path}")


def model(annotation, data):
    """`data` as the generated model the annotation names (a model or a union of models)."""
    candidates = typing.get_args(annotation) or (annotation,)
    errors = []
    for candidate in candidates:
        if hasattr(candidate, "from_dict"):
            try:
                return candidate.from_dict(data)
            except (KeyError, TypeError, ValueError) as error:
                errors.append(f"{candidate.__name__}: {error!r}")
    sys.exit(f"client test FAILED: no generated model of {annotation} takes the job: {errors}")


def as_dict(parsed, what):
    """The generated model's own serialisation of a parsed answer."""
    check(parsed is not None and hasattr(parsed, "to_dict"), f"{what} parses into a generated model",
          f"parsed: {parsed!r}")
    return parsed.to_dict()


def sse_events(text):
    """The events of a text/event-stream body: [{"id", "event", "data"}]; comments are skipped."""
    events = []
    for block in text.replace("\r\n", "\n").replace("\r", "\n").split("\n\n"):
        event = {"event": "message", "data": [], "id": None}
        has_data = False
        for line in block.split("\n"):
            if not line or line.startswith(":"):
                continue
            field, _, value = line.partition(":")
            value = value[1:] if value.startswith(" ") else value
            if field == "data":
                event["data"].append(value)
                has_data = True
            elif field in ("event", "id"):
                event[field] = value
        if has_data:
            event["data"] = json.loads("\n".join(event["data"]))
            events.append(event)
    return events


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", required=True, help="the server's base URL")
    parser.add_argument("--document", default="api/openapi.json")
    parser.add_argument("--job", default="api/examples/bar-s18.json")
    parser.add_argument("--timeout", type=float, default=300, help="seconds per request")
    args = parser.parse_args()

    with open(args.document, encoding="utf-8") as f:
        document = json.load(f)
    with open(args.job, encoding="utf-8") as f:
        job = json.load(f)

    submit = endpoint_module(document, "post", "/jobs")
    read = endpoint_module(document, "get", "/jobs/{id}")
    events = endpoint_module(document, "get", "/jobs/{id}/events")
    body_type = inspect.signature(submit.sync_detailed).parameters["body"].annotation

    client = msm_client.AuthenticatedClient(base_url=args.base, token=os.environ["MSM_TOKEN"],
                                            timeout=httpx.Timeout(args.timeout),
                                            raise_on_unexpected_status=True)
    with client:
        # Submit.
        answer = submit.sync_detailed(client=client, body=model(body_type, job))
        check(answer.status_code == 202, "POST /jobs answers 202 to api/examples/bar-s18.json",
              f"{answer.status_code}: {answer.content[:500]!r}")
        accepted = as_dict(answer.parsed, "the 202 answer")
        job_id = accepted.get("id")
        check(isinstance(job_id, str) and job_id, "the 202 answer has the job's id", repr(accepted))
        check(answer.headers.get("location") == f"/jobs/{job_id}", "Location names the job",
              repr(answer.headers.get("location")))

        # Read it back.
        answer = read.sync_detailed(job_id, client=client)
        check(answer.status_code == 200, "GET /jobs/{id} answers 200", str(answer.status_code))
        view = as_dict(answer.parsed, "the job view")
        check(view.get("id") == job_id, "the job view is of the submitted job", repr(view.get("id")))
        check(view.get("status") in ("queued", "running", "succeeded"),
              "the fresh job is queued, running or succeeded", repr(view.get("status")))

        # Its events, to the end of the stream (after the terminal status).
        # The generated module builds the request (path, auth) and the
        # generated client sends it; the body is parsed here, as no generator
        # parses server-sent events (openapi-python-client would hand a
        # per-event schema the whole stream as one value).
        answer = client.get_httpx_client().request(**events._get_kwargs(job_id))
        check(answer.status_code == 200, "GET /jobs/{id}/events answers 200", str(answer.status_code))
        content_type = answer.headers.get("content-type", "")
        check(content_type.split(";")[0].strip() == "text/event-stream",
              "the events are text/event-stream", content_type)
        stream = sse_events(answer.content.decode("utf-8"))
        kinds = [e["event"] for e in stream]
        check(stream, "the stream has events")
        ids = [int(e["id"]) for e in stream]
        check(all(a < b for a, b in zip(ids, ids[1:])), "event ids increase", repr(ids))
        check(kinds.count("result") == 1, "the stream has one `result` event", repr(kinds))
        check(kinds[-1] == "status" and stream[-1]["data"].get("status") == "succeeded",
              "the last event is `status` succeeded", repr(stream[-1]))
        scene_events = [e for e in stream if e["event"] == "scene"]
        check([e["data"].get("index") for e in scene_events] == list(range(len(job["scenes"]))),
              "one `scene` event per scene, in order", repr([e["data"].get("index") for e in scene_events]))
        streamed_result = next(e["data"] for e in stream if e["event"] == "result")

        # The result.
        answer = read.sync_detailed(job_id, client=client)
        check(answer.status_code == 200, "GET /jobs/{id} answers 200 after the stream ended")
        view = as_dict(answer.parsed, "the finished job view")
        check(view.get("status") == "succeeded", "the job succeeded", repr(view.get("status")))
        result = view.get("result")
        check(isinstance(result, dict) and isinstance(result.get("scenes"), list),
              "the job view has a result with scenes", repr(result)[:500])
        check(len(result["scenes"]) == len(job["scenes"]), "the result has one entry per scene",
              f"{len(result['scenes'])} entries for {len(job['scenes'])} scenes")
        # Compared as sent (the model's to_dict may leave out unset fields).
        check(json.loads(answer.content)["result"] == streamed_result,
              "the `result` event is the job view's result")

        # One refusal, parsed into the generated error model.
        bad = copy.deepcopy(job)
        bad["network"]["spacing"] = -1
        answer = submit.sync_detailed(client=client, body=model(body_type, bad))
        check(answer.status_code == 422, "POST /jobs answers 422 to network.spacing = -1",
              f"{answer.status_code}: {answer.content[:500]!r}")
        error = as_dict(answer.parsed, "the 422 answer").get("error", {})
        check(error.get("field") == "network.spacing", "the refusal names error.field network.spacing",
              repr(error))
        check(error.get("constraint") == "schema", 'the refusal has error.constraint "schema"', repr(error))
        check(isinstance(error.get("message"), str) and error["message"], "the refusal has a message",
              repr(error))

    print(f"client test: {len(CHECKED)} checks passed through the generated client msm_client "
          f"(job {job_id}, {len(stream)} events):")
    for what in CHECKED:
        print(f"  ok  {what}")


if __name__ == "__main__":
    main()
