"""CasADi's scalar C of one lane, rewritten instruction by instruction to GCC vector C.

The translator behind `ftcontrol.simulation.simd`: `_body` takes the statements of
``casadi_f0`` apart, `_translate` gives each ``aNNN = op(...)`` its vector form
(``double __attribute__((vector_size))``, one element per lane), and `_hoist` moves
the time-only instructions into a block evaluated once per ``W`` ticks. The
semantics per instruction are those listed in the `ftcontrol.simulation.simd`
module docstring; an instruction outside the known set raises `Unsupported`.
"""
from __future__ import annotations

import re

__all__ = ["Unsupported", "LIBMVEC"]


class Unsupported(ValueError):
    """The scalar C holds an instruction this translator does not know."""


#: libmvec symbol of each vectorised function, per lane count (x86-64 vector ABI:
#: ``b`` = SSE4 2 lanes, ``d`` = AVX2 4 lanes, ``e`` = AVX-512 8 lanes).
LIBMVEC = {
    2: {"sin": "_ZGVbN2v_sin", "cos": "_ZGVbN2v_cos", "pow": "_ZGVbN2vv_pow"},
    4: {"sin": "_ZGVdN4v_sin", "cos": "_ZGVdN4v_cos", "pow": "_ZGVdN4vv_pow"},
    8: {"sin": "_ZGVeN8v_sin", "cos": "_ZGVeN8v_cos", "pow": "_ZGVeN8vv_pow"},
}

_A = r"a\d+"
_NUM = r"-?(?:\d+\.?\d*(?:e[-+]?\d+)?|casadi_inf)"
_RULES = [
    (re.compile(rf"^({_A})=arg\[0\]\? arg\[0\]\[(\d+)\] : 0;$"), "load"),
    (re.compile(rf"^({_A})=arg\[1\]\? arg\[1\]\[0\] : 0;$"), "tick"),
    (re.compile(rf"^if \(res\[(0|1)\]!=0\) res\[\1\]\[(\d+)\]=({_A});$"), "store"),
    (re.compile(rf"^({_A})=({_NUM});$"), "const"),
    (re.compile(rf"^({_A})=\(({_A}|{_NUM})([-+*/])({_A}|{_NUM})\);$"), "arith"),
    (re.compile(rf"^({_A})=\(({_A}|{_NUM})(<|<=|==|!=|&&|\|\|)({_A}|{_NUM})\);$"), "logic"),
    (re.compile(rf"^({_A})=\(({_A})\?({_A}|{_NUM}):({_A}|{_NUM})\);$"), "select"),
    (re.compile(rf"^({_A})=\(!({_A})\);$"), "not"),
    (re.compile(rf"^({_A})=\(-({_A})\);$"), "neg"),
    (re.compile(rf"^({_A})=([a-z_0-9]+)\(({_A})\);$"), "call1"),
    (re.compile(rf"^({_A})=([a-z_0-9]+)\(({_A}),({_A})\);$"), "call2"),
]


def _operand(tok: str) -> str:
    return tok if tok.startswith("a") else f"bc({tok})"


def _translate(line: str, mvec: dict) -> str:
    for rx, kind in _RULES:
        m = rx.match(line)
        if m is None:
            continue
        g = m.groups()
        if kind == "load":
            return f"{g[0]}=zin[{g[1]}];"
        if kind == "tick":
            return f"{g[0]}=bc(jt);"
        if kind == "store":
            return f"{'zout' if g[0] == '0' else 'sout'}[{g[1]}]={g[2]};"
        if kind == "const":
            return f"{g[0]}=bc({g[1]});"
        if kind == "arith":
            # vector (op) scalar is valid GCC C: the scalar is broadcast.
            return f"{g[0]}=({g[1]}{g[2]}{g[3]});"
        if kind == "logic":
            a, op, b = _operand(g[1]), g[2], _operand(g[3])
            if op in ("&&", "||"):
                return f"{g[0]}=b2d(truth({a}){'&' if op == '&&' else '|'}truth({b}));"
            return f"{g[0]}=b2d({a}{op}{b});"
        if kind == "select":
            return f"{g[0]}=sel(truth({g[1]}),{_operand(g[2])},{_operand(g[3])});"
        if kind == "not":
            return f"{g[0]}=b2d({g[1]}==0.0);"
        if kind == "neg":
            return f"{g[0]}=(-{g[1]});"
        if kind == "call1":
            fn = g[1]
            if fn == "casadi_sq":
                return f"{g[0]}=({g[2]}*{g[2]});"
            if fn in ("casadi_fabs", "fabs"):
                return f"{g[0]}=vfabs({g[2]});"
            if fn == "casadi_sign":
                return f"{g[0]}=vsign({g[2]});"
            if fn in mvec:
                return f"{g[0]}={mvec[fn]}({g[2]});"
            return f"LANES1({g[0]},{fn},{g[2]});"
        if kind == "call2":
            fn = g[1]
            if fn in mvec:
                return f"{g[0]}={mvec[fn]}({g[2]},{g[3]});"
            return f"LANES2({g[0]},{fn},{g[2]},{g[3]});"
    raise Unsupported(f"no vector form for the generated C statement {line!r}")


_VAR = re.compile(_A)


def _hoist(stmts: list, mvec: dict) -> tuple:
    """Split ``stmts`` into the time-only part, vectorised across ticks, and the lane part.

    An instruction is time-only when every operand is a constant, the tick index or
    another time-only value: the references, their derivatives and time-only
    disturbances. They do not depend on the run, so instead of once per tick for all
    lanes they are computed once per block of ``W`` consecutive ticks, one vector
    instruction for the ``W`` ticks (``time_block``): each gets its own slot ``H[K]``
    (CasADi reuses its ``aNNN`` names, so which value a name holds is tracked
    statement by statement). A lane instruction that reads one reads
    ``bc(H[K][kk])``, tick ``kk`` of the block, broadcast to the lanes. Every vector
    operation and libmvec call acts lane by lane, so the values are those of the
    scalar code (and of `lane_math_prelude` for sin/cos/pow).

    Returns
    -------
    tuple
        ``(block statements, lane statements, number of slots)``.
    """
    slot: dict = {}  # aNNN -> K of the time-only value it holds now
    block, lanes = [], []
    for line in stmts:
        if line.startswith("if (res["):
            target, reads = None, _VAR.findall(line.split("=", 1)[1])
        else:
            target, rhs = line.split("=", 1)
            reads = _VAR.findall(rhs)
        vec = _translate(line, mvec)  # also refuses an unknown instruction, time-only or not
        if target is not None and "arg[0]" not in line and all(r in slot for r in reads):
            K = len(block)
            if "arg[1]" in line:
                block.append(f"H[{K}]=jv;")
            else:
                head, tail = vec.split(",", 1) if vec.startswith("LANES") else vec.split("=", 1)
                sep = "," if vec.startswith("LANES") else "="
                head = head.replace(target, f"H[{K}]") if vec.startswith("LANES") else f"H[{K}]"
                block.append(head + sep + _VAR.sub(lambda m: f"H[{slot[m.group(0)]}]", tail))
            slot[target] = K
            continue
        # Time-only operands of a lane instruction: this tick's value, broadcast.
        broadcast = lambda m: f"bc(H[{slot[m.group(0)]}][kk])" if m.group(0) in slot else m.group(0)  # noqa: E731
        if vec.startswith("LANES"):  # LANES1(target, f, x...)
            head, args = vec.split(",", 1)
            lanes.append(head + "," + _VAR.sub(broadcast, args))
        else:
            lhs, rhs = vec.split("=", 1)
            lanes.append(f"{lhs}={_VAR.sub(broadcast, rhs)}")
        if target is not None:
            slot.pop(target, None)
    return block, lanes, len(block)


def _body(source: str) -> tuple:
    """Preamble (helpers, defines) and the statements of ``casadi_f0`` of CasADi's C."""
    if source.count("static int casadi_f") != 1:
        raise Unsupported("the one-lane step calls other generated functions")
    head, rest = source.split("static int casadi_f0(", 1)
    block = rest[rest.index("{") + 1 : rest.index("\n}\n")]
    decls, stmts = [], []
    for raw in block.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith("casadi_real "):
            decls.append(line[len("casadi_real "):])
        elif line == "return 0;":
            continue
        else:
            stmts.append(line)
    return head, decls, stmts
