"""A Python FMI 2.0 host on the standard library only (ctypes), for Pythons without FMPy or numpy.

    python3 ctypes_host.py UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS

The same protocol and output as c_host.c: input k of step s is ((s + k) % 5) * 0.5, then
"output <vr> <repr>" after the last step; the FMU's log lines go to stderr. Exit status 1 when an
FMI call fails (fmi2Instantiate included), 2 on usage errors.
"""

from __future__ import annotations

import ctypes
import sys

STATUS = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
# The logger is variadic; on x86-64 Linux the first variadic argument arrives where a sixth fixed
# one would, so declaring it reads the text the wrapper passes as logger(..., "%s", text).
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                          ctypes.c_char_p)
ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOCATE), ("freeMemory", FREE),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


def _log(env, name, status, category, message, argument):
    label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
    text = argument if message == b"%s" else message
    print(f"[{label}] {(text or b'').decode('utf-8', 'replace')}", file=sys.stderr)


def _vrs(text: str):
    values = [] if text == "-" else [int(v) for v in text.split(",")]
    return (ctypes.c_uint * len(values))(*values), len(values)


def main(argv) -> int:
    if len(argv) != 7:
        print(__doc__, file=sys.stderr)
        return 2
    directory, identifier, guid, steps, h, ins, outs = argv
    steps, h = int(steps), float(h)
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = ctypes.c_void_p, (ctypes.c_size_t, ctypes.c_size_t)
    libc.free.argtypes = (ctypes.c_void_p,)
    fmu = ctypes.CDLL(f"{directory}/binaries/linux64/{identifier}.so")
    fmu.fmi2Instantiate.restype = ctypes.c_void_p
    fmu.fmi2Instantiate.argtypes = (ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int)
    keep = Callbacks(LOGGER(_log), ALLOCATE(libc.calloc), FREE(libc.free), None, None)
    component = fmu.fmi2Instantiate(b"ctypes_host", 1, guid.encode(), f"file://{directory}/resources".encode(),
                                    ctypes.byref(keep), 0, 0)
    if not component:
        print("ctypes_host: fmi2Instantiate failed", file=sys.stderr)
        return 1
    handle = ctypes.c_void_p(component)
    for function in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                     "fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2Terminate"):
        getattr(fmu, function).restype = ctypes.c_int
    fmu.fmi2FreeInstance.restype = None

    def check(status, call):
        if status != 0:
            raise SystemExit(f"ctypes_host: {call} returned {STATUS[status] if 0 <= status < 6 else status}")

    check(fmu.fmi2SetupExperiment(handle, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0)),
          "fmi2SetupExperiment")
    check(fmu.fmi2EnterInitializationMode(handle), "fmi2EnterInitializationMode")
    check(fmu.fmi2ExitInitializationMode(handle), "fmi2ExitInitializationMode")
    in_vrs, n_in = _vrs(ins)
    out_vrs, n_out = _vrs(outs)
    values_in, values_out = (ctypes.c_double * max(n_in, 1))(), (ctypes.c_double * max(n_out, 1))()
    for step in range(steps):
        for k in range(n_in):
            values_in[k] = ((step + k) % 5) * 0.5
        check(fmu.fmi2SetReal(handle, in_vrs, ctypes.c_size_t(n_in), values_in), "fmi2SetReal")
        check(fmu.fmi2DoStep(handle, ctypes.c_double(step * h), ctypes.c_double(h), 1), "fmi2DoStep")
        check(fmu.fmi2GetReal(handle, out_vrs, ctypes.c_size_t(n_out), values_out), "fmi2GetReal")
    for k in range(n_out):
        print(f"output {out_vrs[k]} {values_out[k]!r}")
    check(fmu.fmi2Terminate(handle), "fmi2Terminate")
    fmu.fmi2FreeInstance(handle)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
