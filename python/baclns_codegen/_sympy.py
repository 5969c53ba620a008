"""``Law.to_sympy()``: the law's expressions as SymPy objects (SymPy is optional)."""

import re

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _sympy():
    try:
        import sympy
    except ImportError as e:  # pragma: no cover - exercised without SymPy installed
        raise ImportError(
            "Law.to_sympy() needs SymPy: pip install sympy "
            "(or pip install 'baclns-codegen[sympy]')"
        ) from e
    return sympy


def _functions(sympy):
    """The system-file grammar's functions and constants as SymPy objects."""
    return {
        "sin": sympy.sin,
        "cos": sympy.cos,
        "tan": sympy.tan,
        "asin": sympy.asin,
        "acos": sympy.acos,
        "atan": sympy.atan,
        "sinh": sympy.sinh,
        "cosh": sympy.cosh,
        "tanh": sympy.tanh,
        "exp": sympy.exp,
        "log": sympy.log,
        "sqrt": sympy.sqrt,
        "abs": sympy.Abs,
        "atan2": sympy.atan2,
        "pow": sympy.Pow,
        "min": sympy.Min,
        "max": sympy.Max,
        "sign": sympy.sign,
        "pi": sympy.pi,
        "e": sympy.E,
    }


def parse(text, sympy=None):
    """One expression of the system-file grammar (``^`` or ``**`` for powers) as SymPy.

    Every identifier that is not a function or a constant of the grammar becomes a real
    ``Symbol`` of that name (so a parameter called ``I`` or ``S`` stays a symbol).
    """
    sympy = sympy or _sympy()
    from sympy.parsing.sympy_parser import (
        convert_xor,
        parse_expr,
        standard_transformations,
    )

    names = _functions(sympy)
    local = dict(names)
    for ident in set(_IDENT.findall(text)):
        if ident not in names:
            local[ident] = sympy.Symbol(ident, real=True)
    return parse_expr(
        text,
        local_dict=local,
        transformations=standard_transformations + (convert_xor,),
    )


def _rhs(text):
    """``"z1 = theta"`` -> ``"theta"``."""
    return text.split("=", 1)[1] if "=" in text else text


def to_sympy(law):
    """See ``Law.to_sympy``."""
    sympy = _sympy()
    out = {}
    if law.law is None:
        out["law"] = None
    else:
        lhs, rhs = law.law.split("=", 1)
        out["law"] = sympy.Eq(sympy.Symbol(lhs.strip(), real=True), parse(rhs, sympy))
    out["errors"] = [None if e is None else parse(_rhs(e), sympy) for e in law.errors]
    out["virtual_controls"] = [None if a is None else parse(a, sympy) for a in law.virtual_controls]
    for key in ("lyapunov", "lyapunov_derivative"):
        value = getattr(law, key)
        out[key] = None if value is None else parse(value, sympy)
    if law.update_law is not None:
        out["update_law"] = {name: parse(e, sympy) for name, e in law.update_law.items()}
    return out
