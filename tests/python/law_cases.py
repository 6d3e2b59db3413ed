"""Generated Python laws, one per way a law can break its contract (issue 24, class 4).

``write_laws(path)`` writes a module of law classes: each bad return value, each
BaseException raised from ``update`` or the constructor, printing laws and laws that end
their own process; ``write_import_law(path, exc)`` a file that raises at import. The cases
are data here; test_law_faults.py flies them through pyquad and the command line.
"""

from __future__ import annotations

import builtins
from pathlib import Path

HOVER = "[51.012, 0.0, 0.0, 0.0]"  # U1 = m g: hover, the other torques 0

#: Element values that are not real numbers, put at each of U1..U4 in turn.
BAD_ELEMENTS = {
    "str": "'51.0'",
    "bool": "True",
    "numpy_bool": "np.bool_(True)",
    "none": "None",
    "list": "[51.0]",
    "dict": "{}",
    "complex": "1j",
    "bytes": "b'1'",
    "object": "object()",
    "numpy_str": "np.str_('1')",
}
#: Non-finite values, at each of U1..U4 (and phi_d, theta_d of a 6-value return).
NON_FINITE = {"nan": "math.nan", "inf": "math.inf", "minus_inf": "-math.inf"}
#: Whole return values that are not 4 or 6 real numbers.
BAD_WHOLE = {
    "none": "None",
    "str": "'four'",
    "scalar": "51.0",
    "dict": "{'U1': 51.0}",
    "set": "{51.0, 0.0, 1.0, 2.0}",
    "generator": "(v for v in [51.0, 0.0, 0.0, 0.0])",
    "empty": "[]",
    "three": "[51.0, 0.0, 0.0]",
    "five": "[51.0, 0.0, 0.0, 0.0, 0.0]",
    "seven": "[51.0] + [0.0] * 6",
    "long_range": "range(10**9)",
    "nested": "[[51.0, 0.0], [0.0, 0.0]]",
    "array_2x2": "np.zeros((2, 2))",
    "array_4x1": "np.zeros((4, 1))",
    "array_0d": "np.array(51.0)",
    "array_str": "np.array(['51', '0', '0', '0'])",
    "array_bool": "np.ones(4, dtype=bool)",
    "array_complex": "np.zeros(4, dtype=complex)",
    "array_object_none": "np.array([51.0, 0.0, 0.0, None], dtype=object)",
    "array_nan": "np.array([51.0, np.nan, 0.0, 0.0])",
    "large_int": "[10**400, 0, 0, 0]",
    "broken_len": "BrokenLen()",
    "exiting_len": "ExitingLen()",
}
#: Returns that keep the contract: the run must fly.
GOOD = {
    "tuple": "(51.012, 0.0, 0.0, 0.0)",
    "ints": "[51, 0, 0, 0]",
    "six": "[51.012, 0.0, 0.0, 0.0, 0.0, 0.0]",
    "numpy_float32": "[np.float32(51.012), np.float32(0), np.float32(0), np.float32(0)]",
    "numpy_int64": "[np.int64(51), np.int64(0), np.int64(0), np.int64(0)]",
    "array": "np.array([51.012, 0.0, 0.0, 0.0])",
    "array_float32": "np.array([51.012, 0, 0, 0], dtype=np.float32)",
    "array_int": "np.array([51, 0, 0, 0])",
    "array_six": "np.zeros(6) + [51.012, 0, 0, 0, 0, 0]",
    "array_object_floats": "np.array([51.012, 0.0, 0.0, 0.0], dtype=object)",
    "zero_d_arrays": "[np.array(51.012), np.array(0.0), np.array(0.0), np.array(0.0)]",
    "fraction": "[Fraction(51), Fraction(0), 0.0, 0.0]",
    "namedtuple": "U(51.012, 0.0, 0.0, 0.0)",
}


def return_cases() -> dict[str, tuple[str, bool]]:
    """case name -> (return expression, whether it keeps the contract)."""
    cases: dict[str, tuple[str, bool]] = {}
    names = ("U1", "U2", "U3", "U4", "phi_d", "theta_d")
    for kind, value in BAD_ELEMENTS.items():
        for i in range(4):
            u = ["51.012", "0.0", "0.0", "0.0"]
            u[i] = value
            cases[f"{kind}_at_{names[i]}"] = (f"[{', '.join(u)}]", False)
    for kind, value in NON_FINITE.items():
        for i in range(6):
            u = ["51.012", "0.0", "0.0", "0.0", "0.0", "0.0"]
            u[i] = value
            cases[f"{kind}_at_{names[i]}"] = (f"[{', '.join(u)}]", False)
    for kind, value in BAD_WHOLE.items():
        cases[f"whole_{kind}"] = (value, False)
    for kind, value in GOOD.items():
        cases[f"good_{kind}"] = (value, True)
    return cases


def base_exceptions() -> list[type]:
    """Every BaseException of the builtins but KeyboardInterrupt (Ctrl-C), subclasses
    first found first."""
    seen: list[type] = []
    todo = [BaseException]
    while todo:
        cls = todo.pop(0)
        if cls.__module__ == "builtins" and cls is not KeyboardInterrupt and cls not in seen:
            seen.append(cls)
        todo.extend(cls.__subclasses__())
    return [c for c in seen if getattr(builtins, c.__name__, None) is c]


def raise_expression(cls: type) -> str:
    """Python source that builds an instance of the builtin exception ``cls``."""
    name = cls.__name__
    if issubclass(cls, UnicodeDecodeError):
        return f"{name}('utf-8', b'\\xff', 0, 1, 'boom')"
    if issubclass(cls, UnicodeEncodeError):
        return f"{name}('ascii', 'x', 0, 1, 'boom')"
    if issubclass(cls, UnicodeTranslateError):
        return f"{name}('x', 0, 1, 'boom')"
    group = getattr(builtins, "BaseExceptionGroup", None)  # Python 3.11+
    if group is not None and cls is group:
        return f"{name}('boom', [SystemExit(0)])"
    if group is not None and issubclass(cls, group):
        return f"{name}('boom', [ValueError('inner')])"
    if cls is SystemExit:
        return "SystemExit(0)"
    return f"{name}('boom')"


PRELUDE = '''"""Generated by tests/python/law_cases.py."""
import collections
import math
import os
import signal
import sys
import time
from fractions import Fraction

import numpy as np

U = collections.namedtuple("U", "u1 u2 u3 u4")


class BrokenLen:
    def __len__(self):
        raise RuntimeError("no length")


class ExitingLen:
    def __len__(self):
        sys.exit(3)


class MyBaseException(BaseException):
    pass


class Base:
    params = [("z.kp", 0.0, 50.0), ("z.kd", 0.0, 50.0)]
    defaults = [4.0, 4.0]

    def __init__(self, gains):
        self.gains = list(gains)

    def update(self, t, state, reference):
        return [51.012, 0.0, 0.0, 0.0]
'''

#: Laws that end their own process: case -> the statement in update.
PROCESS_ENDS = {
    "os_exit_0": "os._exit(0)",
    "os_exit_1": "os._exit(1)",
    "os_exit_2": "os._exit(2)",
    "os_exit_3": "os._exit(3)",
    "segfault": "import ctypes; ctypes.string_at(0)",
    "abort": "os.abort()",
    "sigkill": "os.kill(os.getpid(), signal.SIGKILL)",
}
#: Laws that print while flying: case -> the statement in update.
PRINTS = {
    "print": "print('law says hello', t)",
    "stdout_write": "sys.stdout.write('law says hello\\n')",
    "fd_write": "os.write(1, b'law says hello\\n')",
}


def _law(cls: str, update: str, init: str | None = None) -> str:
    text = f"\n\nclass {cls}(Base):\n    name = {cls.lower()!r}\n"
    if init is not None:
        text += f"\n    def __init__(self, gains):\n        {init}\n"
    return text + f"\n    def update(self, t, state, reference):\n        {update}\n"


def write_laws(path: Path) -> Path:
    """The module of every generated law: Ret_<case>, Update_<exc>, Init_<exc>,
    End_<case>, Print_<case>, Slow (sleeps in update), Fails (raises ValueError)."""
    parts = [PRELUDE]
    for case, (expr, _) in return_cases().items():
        parts.append(_law(f"Ret_{case}", f"return {expr}"))
    raisers = [(c.__name__, raise_expression(c)) for c in base_exceptions()]
    raisers.append(("MyBaseException", "MyBaseException('boom')"))
    raisers.append(("SystemExit_none", "SystemExit()"))
    raisers.append(("SystemExit_text", "SystemExit('bye')"))
    for name, expr in raisers:
        parts.append(_law(f"Update_{name}", f"raise {expr}"))
        parts.append(_law(f"Init_{name}", "return [51.012, 0.0, 0.0, 0.0]", f"raise {expr}"))
    parts.append(_law("Update_KeyboardInterrupt", "raise KeyboardInterrupt"))
    for case, stmt in PROCESS_ENDS.items():
        parts.append(_law(f"End_{case}", f"{stmt}\n        return {HOVER}"))
    for case, stmt in PRINTS.items():
        parts.append(_law(f"Print_{case}", f"{stmt}\n        return {HOVER}"))
    parts.append(_law("Slow", f"time.sleep(0.01)\n        return {HOVER}"))
    once = "if t == 0:\n            os.write(1, b'law says hello\\n')"
    parts.append(_law("Print_once", f"{once}\n        return {HOVER}"))
    parts.append(_law("Fails", "raise ValueError('the law is broken')"))
    path.write_text("".join(parts))
    return path


def raiser_names() -> list[str]:
    """The names of Update_<name> / Init_<name> in write_laws' module."""
    return [c.__name__ for c in base_exceptions()] + [
        "MyBaseException",
        "SystemExit_none",
        "SystemExit_text",
    ]


def write_import_law(path: Path, statement: str) -> Path:
    """A law file whose import runs ``statement`` (e.g. ``raise SystemExit(0)``)."""
    path.write_text(
        "import sys\n\n\nclass MyBaseException(BaseException):\n    pass\n\n\n"
        f"{statement}\n\n\nclass Law:\n    params = [('z.kp', 0.0, 1.0)]\n"
        "    defaults = [0.5]\n\n    def __init__(self, gains):\n        pass\n\n"
        "    def update(self, t, state, reference):\n        return [51.012, 0.0, 0.0, 0.0]\n"
    )
    return path
