"""The system-file grammar in SymPy, shared by bench/baclns_derive.py and bench/baclns_sim.py.

BaCLNS works over the symbols x1..xn and u, so `parser` renames the system's states and
input to those while parsing; every other name is a plain symbol (so a parameter called
`beta` or `S` does not turn into a SymPy function or constant).
"""

import sympy as sp
from sympy.parsing.sympy_parser import (
    convert_xor,
    parse_expr,
    standard_transformations,
)

# The system-file grammar's functions and constants, by their names there.
FUNCTIONS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
    "atan": sp.atan, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "exp": sp.exp,
    "log": sp.log, "sqrt": sp.sqrt, "abs": sp.Abs, "atan2": sp.atan2, "pow": sp.Pow,
    "min": sp.Min, "max": sp.Max, "sign": sp.sign, "pi": sp.pi, "e": sp.E,
}


def parser(states, input_name, symbols):
    """(x, u, parse): the symbols x1..xn and u, and a function from an expression in the
    system-file grammar (over `states`, `input_name` and `symbols`) to SymPy over them."""
    x = sp.symbols(f"x1:{len(states) + 1}")
    u = sp.Symbol("u")
    names = dict(FUNCTIONS)
    names.update({c: sp.Symbol(c) for c in symbols})
    names.update({s: sp.Symbol(s) for s in states})
    names[input_name] = sp.Symbol(input_name)
    rename = {sp.Symbol(s): x[i] for i, s in enumerate(states)}
    rename[sp.Symbol(input_name)] = u
    tr = standard_transformations + (convert_xor,)

    def parse(text):
        return parse_expr(text, local_dict=names, transformations=tr).xreplace(rename)

    return x, u, parse
