"""Writes a baclns-codegen dataset with its K shards run as Ray tasks.

    python examples/dataset_ray.py --family examples/dataset/family.toml \\
        --count 100000 --seed 7 --shards 16 -o out

Each task runs `baclns-codegen dataset --shard I/K` into a scratch folder of the worker and
returns the part's bytes; the driver writes the parts into the output folder, then runs
`baclns-codegen dataset --manifest-only` there. Rows are pure functions of (family, seed, id),
so the files are the same as those of one process running `--shards K` (the test
tests/python/check_dataset_ray.py compares the manifests' shard hashes).

Without --address this starts a local Ray on this machine. On an existing cluster pass its
address (`--address auto` on a node of the cluster, or `ray://HEAD:10001` from outside) and
put the `baclns-codegen` binary on every worker's PATH (or give its path with --binary; it
must exist at that path on the workers). The family file is sent to the workers with the
task, so it need not be on their file systems. docs/dataset.md has the details.
"""

import argparse
import os
import subprocess
import sys
import tempfile

import ray


@ray.remote
def run_shard(binary, family_name, family_bytes, count, seed, index, shards, timings):
    """Writes shard `index` of `shards` in a scratch folder; returns (file name, bytes, report)."""
    with tempfile.TemporaryDirectory() as tmp:
        family = os.path.join(tmp, family_name)
        with open(family, "wb") as fh:
            fh.write(family_bytes)
        out = os.path.join(tmp, "out")
        args = [binary, "dataset", "--family", family, "--count", str(count), "--seed",
                str(seed), "--shard", f"{index}/{shards}", "-o", out]
        if timings:
            args.append("--timings")
        done = subprocess.run(args, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"shard {index}/{shards} failed:\n{done.stderr}")
        name = f"part-{index:05d}-of-{shards:05d}.parquet"
        with open(os.path.join(out, name), "rb") as fh:
            # "wrote DIR/part-...: ids 0..30, 30 rows, 0 rejected": the counts.
            return name, fh.read(), done.stdout.splitlines()[0].split(": ", 1)[-1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--family", required=True, help="the family file")
    p.add_argument("--count", type=int, required=True, help="the number of rows N")
    p.add_argument("--seed", type=int, required=True, help="the seed S")
    p.add_argument("--shards", type=int, required=True, help="the number of shards K (Ray tasks)")
    p.add_argument("-o", "--output", required=True, help="the output folder")
    p.add_argument("--binary", default="baclns-codegen", help="the baclns-codegen binary")
    p.add_argument("--address", default=None,
                   help="a Ray cluster to connect to (default: start a local one)")
    p.add_argument("--num-cpus", type=int, default=None,
                   help="CPUs of the local Ray (default: all)")
    p.add_argument("--timings", action="store_true", help="write derive_ms")
    args = p.parse_args(argv)

    with open(args.family, "rb") as fh:
        family_bytes = fh.read()
    family_name = os.path.basename(args.family)
    if args.address is None:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=args.address)
    try:
        tasks = [
            run_shard.remote(args.binary, family_name, family_bytes, args.count, args.seed,
                             i, args.shards, args.timings)
            for i in range(args.shards)
        ]
        os.makedirs(args.output, exist_ok=True)
        for task in tasks:
            name, data, report = ray.get(task)
            path = os.path.join(args.output, name)
            temp = os.path.join(args.output, f".{name}.tmp-{os.getpid()}")
            with open(temp, "wb") as fh:
                fh.write(data)
            os.replace(temp, path)
            print(f"ray: wrote {path}: {report}")
    finally:
        ray.shutdown()

    # The manifest, from the parts now in the folder (the family file is read again here,
    # so the manifest names it as the driver was given it).
    family = os.path.join(tempfile.mkdtemp(), family_name)
    with open(family, "wb") as fh:
        fh.write(family_bytes)
    args_manifest = [args.binary, "dataset", "--family", family, "--count", str(args.count),
                     "--seed", str(args.seed), "--shards", str(args.shards), "--manifest-only",
                     "-o", args.output]
    if args.timings:
        args_manifest.append("--timings")
    done = subprocess.run(args_manifest, capture_output=True, text=True)
    sys.stderr.write(done.stderr)
    if done.returncode != 0:
        return done.returncode
    print(done.stdout, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
