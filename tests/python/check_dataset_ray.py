"""The Ray driver examples/dataset_ray.py writes the same dataset as one process.

    python check_dataset_ray.py BINARY FAMILY.toml WORKDIR

Runs `BINARY dataset --shards 4` in one process, then examples/dataset_ray.py with the four
shards as tasks of a local Ray (`ray.init()`), and checks that both manifests are equal, in
particular the SHA-256 of every shard, and that the parts are byte-identical.
"""

import json
import os
import subprocess
import sys
import time

COUNT = 120
SEED = 11
SHARDS = 4


def main():
    binary, family, work = sys.argv[1:4]
    here = os.path.dirname(os.path.abspath(__file__))
    driver = os.path.join(here, "..", "..", "examples", "dataset_ray.py")
    single = os.path.join(work, "single")
    distributed = os.path.join(work, "ray")
    subprocess.run([binary, "dataset", "--family", family, "--count", str(COUNT), "--seed",
                    str(SEED), "--shards", str(SHARDS), "-o", single],
                   check=True, capture_output=True)
    start = time.monotonic()
    subprocess.run([sys.executable, driver, "--family", family, "--count", str(COUNT),
                    "--seed", str(SEED), "--shards", str(SHARDS), "-o", distributed,
                    "--binary", binary, "--num-cpus", "2"], check=True)
    elapsed = time.monotonic() - start
    with open(os.path.join(single, "manifest.json")) as fh:
        a = json.load(fh)
    with open(os.path.join(distributed, "manifest.json")) as fh:
        b = json.load(fh)
    hashes_a = [p["sha256"] for p in a["parts"]]
    hashes_b = [p["sha256"] for p in b["parts"]]
    assert len(hashes_a) == SHARDS and hashes_a == hashes_b, (hashes_a, hashes_b)
    assert a == b, "the manifests differ"
    for p in a["parts"]:
        with open(os.path.join(single, p["file"]), "rb") as x, \
                open(os.path.join(distributed, p["file"]), "rb") as y:
            assert x.read() == y.read(), p["file"]
    print(f"ray: {SHARDS} shards as Ray tasks in {elapsed:.1f} s, shard hashes equal to the "
          f"single-process run ({a['rows']} rows)")


if __name__ == "__main__":
    main()
