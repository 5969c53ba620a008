"""Reads a baclns-codegen dataset with pyarrow and Hugging Face `datasets`, re-derives every
row's law with the command line, and re-checks a sample of rows independently.

    python check_dataset.py BINARY FAMILY.toml WORKDIR

Writes a dataset of the family (200 rows, seed 3, two shards) into WORKDIR/out, then checks:

- pyarrow reads every part with the documented columns and types, the ids increase, and the
  counts agree with manifest.json;
- `datasets.load_dataset("parquet", data_files=...)` reads the same rows;
- for every row, `BINARY law ROW.toml --format json` on the row's `system_toml` gives the
  row's `law`, `errors`, `lyapunov` and `lyapunov_derivative` exactly;
- for 100 rows, at random states, from the row's strings only: `V' = sum z_i z_i'` with
  `z_i'` the derivative of the `errors` strings along the dynamics of `system_toml` under the
  `law` (complex-step differentiation, exact to rounding), and `V' + sum k_i z_i^2 = 0`
  (backstepping) or `z_n' + k_n z_n = 0` (baclns); and the stored trajectories start at the
  file's initial state with V not growing (backstepping).

Exits non-zero on the first failure.
"""

import cmath
import glob
import json
import os
import random
import subprocess
import sys
import tomllib

import pyarrow.parquet as pq

COUNT = 200
SEED = 3
SHARDS = 2


def run(*args):
    return subprocess.run(args, check=True, capture_output=True, text=True)


FUNCS = {
    name: getattr(cmath, name)
    for name in ["sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh",
                 "exp", "log", "sqrt"]
}
FUNCS.update({"pi": cmath.pi, "e": cmath.e, "pow": lambda a, b: a ** b})


def compile_expr(text):
    """An expression of the system-file grammar as a Python code object (`^` is `**`)."""
    return compile(text.strip().replace("^", "**"), "<expr>", "eval")


def evaluate(code, env):
    return eval(code, {"__builtins__": {}}, {**FUNCS, **env})


def check_row(row, rng):
    sys_file = tomllib.loads(row["system_toml"])
    states = sys_file["states"]
    n = len(states)
    params = dict(sys_file.get("parameters", {}))
    gains = {f"k{i + 1}": float(k) for i, k in enumerate(sys_file["controller"]["gains"])}
    consts = {**params, **gains}
    dynamics = [compile_expr(sys_file["dynamics"][s]) for s in states]
    lhs, rhs = row["law"].split("=", 1)
    assert lhs.strip() == sys_file["input"], row["law"]
    law = compile_expr(rhs)
    errors = [compile_expr(z) for z in row["errors"]]
    vdot_row = compile_expr(row["lyapunov_derivative"])
    h = 1e-30
    for _ in range(10):
        x = [rng.uniform(-1.0, 1.0) for _ in range(n)]
        env = {**consts, **dict(zip(states, x))}
        u = evaluate(law, env).real
        f = [evaluate(d, {**env, sys_file["input"]: u}).real for d in dynamics]
        z = [evaluate(e, env).real for e in errors]
        zdot = []
        for e in errors:
            # dz/dt = grad z . f, each partial derivative by a complex step of size h.
            total = 0.0
            for j, s in enumerate(states):
                shifted = dict(env)
                shifted[s] = complex(x[j], h)
                total += evaluate(e, shifted).imag / h * f[j]
            zdot.append(total)
        vdot = sum(zi * zd for zi, zd in zip(z, zdot))
        scale = sum(abs(zi * zd) for zi, zd in zip(z, zdot)) + 1e-12
        if row["method"] == "backstepping":
            kz2 = sum(gains[f"k{i + 1}"] * z[i] ** 2 for i in range(n))
            residual = abs(vdot + kz2) / (scale + kz2)
            assert residual < 1e-8, (row["id"], "V' + sum k z^2", residual, x)
            zenv = {f"z{i + 1}": z[i] for i in range(n)}
            stated = evaluate(vdot_row, {**consts, **zenv}).real
        else:
            last = zdot[-1] + gains[f"k{n}"] * z[-1]
            residual = abs(last) / (abs(zdot[-1]) + abs(gains[f"k{n}"] * z[-1]) + 1e-12)
            assert residual < 1e-8, (row["id"], "z_n' + k_n z_n", residual, x)
            stated = evaluate(vdot_row, env).real
        assert abs(stated - vdot) <= 1e-8 * (scale + abs(stated)) + 1e-12, (
            row["id"], "lyapunov_derivative", stated, vdot)


def main():
    binary, family, work = sys.argv[1:4]
    out = os.path.join(work, "out")
    run(binary, "dataset", "--family", family, "--count", str(COUNT), "--seed", str(SEED),
        "--shards", str(SHARDS), "-o", out)
    with open(os.path.join(out, "manifest.json")) as fh:
        manifest = json.load(fh)
    files = sorted(glob.glob(os.path.join(out, "*.parquet")))
    assert [os.path.basename(f) for f in files] == [p["file"] for p in manifest["parts"]], files

    # pyarrow
    tables = [pq.read_table(f) for f in files]
    for table, part in zip(tables, manifest["parts"]):
        assert table.num_rows == part["rows"], (table.num_rows, part)
        assert table.column_names == manifest["columns"], table.column_names
    rows = [r for t in tables for r in t.to_pylist()]
    assert len(rows) == manifest["rows"] > COUNT // 2, (len(rows), manifest["rows"])
    ids = [r["id"] for r in rows]
    assert ids == sorted(ids) and len(set(ids)) == len(ids), "ids increase"
    assert all(0 <= i < COUNT and r["seed"] == SEED for i, r in zip(ids, rows))
    rejected = sum(manifest["rejected"].values())
    assert manifest["rows"] + rejected == COUNT, manifest
    schema = tables[0].schema
    assert str(schema.field("x").type) == "list<item: list<item: double>>", schema
    assert str(schema.field("certificate").type).startswith("struct<statement: string"), schema
    assert all(r["derive_ms"] is None for r in rows), "derive_ms is null without --timings"
    print(f"pyarrow: {len(rows)} rows in {len(files)} parts, {rejected} rejected")

    # Hugging Face datasets
    os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    import datasets
    ds = datasets.load_dataset("parquet", data_files=files, split="train",
                               cache_dir=os.path.join(work, "hf-cache"))
    assert len(ds) == len(rows), (len(ds), len(rows))
    assert ds.column_names == manifest["columns"], ds.column_names
    for k in [0, len(rows) // 2, len(rows) - 1]:
        assert ds[k]["id"] == rows[k]["id"] and ds[k]["law"] == rows[k]["law"]
        assert ds[k]["x"] == rows[k]["x"]
    print(f"datasets: {len(ds)} rows, columns {', '.join(ds.column_names)}")

    # Every law re-derived by the command line from its system text.
    sysdir = os.path.join(work, "systems")
    os.makedirs(sysdir, exist_ok=True)
    for r in rows:
        path = os.path.join(sysdir, f"row_{r['id']}.toml")
        with open(path, "w") as fh:
            fh.write(r["system_toml"])
        got = json.loads(run(binary, "law", path, "--format", "json").stdout)
        for key in ["law", "errors", "lyapunov", "lyapunov_derivative", "method"]:
            assert got[key] == r[key], (r["id"], key, got[key], r[key])
        assert got["certificate"]["exact"] is True, r["id"]
    print(f"law --format json: all {len(rows)} laws identical")

    # 100 rows re-checked from their strings alone.
    rng = random.Random(12345)
    sample = rng.sample(rows, min(100, len(rows)))
    for r in sample:
        check_row(r, rng)
        sys_file = tomllib.loads(r["system_toml"])
        x0 = [float(v) for v in sys_file["simulation"]["initial_state"]]
        assert r["x"][0] == x0, (r["id"], r["x"][0], x0)
        assert len(r["t"]) == len(r["x"]) == len(r["u"]) == len(r["V"])
        if r["method"] == "backstepping":
            assert r["V"][-1] <= r["V"][0] * (1 + 1e-9) + 1e-12, (r["id"], r["V"][0], r["V"][-1])
    methods = sorted({r["method"] for r in sample})
    print(f"independent check: {len(sample)} rows ({', '.join(methods)}), 10 random states each")


if __name__ == "__main__":
    main()
