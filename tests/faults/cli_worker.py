"""Runs CLI invocations sent as JSON lines on stdin, one at a time, and answers each with its
exit code, stdout, stderr and whether an exception escaped (what would be a traceback).

One long-lived process serves many fuzzed invocations, so the examples cost milliseconds rather
than an interpreter start each; the test kills it if an answer takes too long (a hang).
"""

import contextlib
import io
import json
import sys
import traceback


def _run(prog: str, argv: list[str]) -> dict:
    if prog == "offboard-fxt":
        from offboard_fxt.cli import main
    else:
        from sitl_plant.cli import main
    out, err = io.StringIO(), io.StringIO()
    escaped = ""
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # noqa: BLE001 - exactly what the test looks for
            escaped = traceback.format_exc()
            code = None
    return {"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(), "escaped": escaped}


def main() -> None:
    for line in sys.stdin:
        req = json.loads(line)
        rep = _run(req["prog"], req["argv"])
        sys.__stdout__.write(json.dumps(rep) + "\n")
        sys.__stdout__.flush()


if __name__ == "__main__":
    main()
