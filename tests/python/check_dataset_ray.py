"""The Ray driver examples/dataset_ray.py writes the same dataset as one process.

    python check_dataset_ray.py BINARY FAMILY.toml WORKDIR

Runs `BINARY dataset --shards 4` in one process, then examples/dataset_ray.py with the four
shards as tasks of a local Ray (`ray.init()`), and checks that both manifests are equal, in
particular the SHA-256 of every shard, that the parts are byte-identical, and that the four
tasks derived each row once: their reports name the four shards, whose blocks of ids
follow each other and cover all COUNT rows, with the same counts as the one process.
"""

import json
import os
import re
import subprocess
import sys
import time

COUNT = 120
SEED = 11
SHARDS = 4


PART_REPORT = re.compile(
    r"wrote .*part-(\d+)-of-(\d+)\.parquet: ids (\d+)\.\.(\d+), (\d+) rows, (\d+) rejected")


def part_reports(stdout, prefix):
    """Shard index -> (first id, end id, rows, rejected) from the `wrote PART: ...` lines."""
    parts = {}
    for line in stdout.splitlines():
        if not line.startswith(prefix):
            continue
        m = PART_REPORT.match(line[len(prefix):])
        if m:
            index, of, first, last, rows, rejected = map(int, m.groups())
            assert of == SHARDS and index not in parts, line
            parts[index] = (first, last, rows, rejected)
    return parts


def main():
    binary, family, work = sys.argv[1:4]
    here = os.path.dirname(os.path.abspath(__file__))
    driver = os.path.join(here, "..", "..", "examples", "dataset_ray.py")
    single = os.path.join(work, "single")
    distributed = os.path.join(work, "ray")
    done = subprocess.run([binary, "dataset", "--family", family, "--count", str(COUNT),
                           "--seed", str(SEED), "--shards", str(SHARDS), "-o", single],
                          check=True, capture_output=True, text=True)
    single_parts = part_reports(done.stdout, "")
    start = time.monotonic()
    done = subprocess.run([sys.executable, driver, "--family", family, "--count", str(COUNT),
                           "--seed", str(SEED), "--shards", str(SHARDS), "-o", distributed,
                           "--binary", binary, "--num-cpus", "2"], capture_output=True, text=True)
    elapsed = time.monotonic() - start
    sys.stdout.write(done.stdout)
    sys.stderr.write(done.stderr)
    if done.returncode != 0:
        sys.exit(f"the Ray driver exited with {done.returncode}")
    ray_parts = part_reports(done.stdout, "ray: ")
    # Each task derived its own block of rows and no other: the blocks of the four shards
    # follow each other from 0 to COUNT, every id in a block is a row or a rejection, and
    # the counts are those of the one process.
    assert sorted(ray_parts) == list(range(SHARDS)), sorted(ray_parts)
    end = 0
    for index in range(SHARDS):
        first, last, rows, rejected = ray_parts[index]
        assert first == end and rows + rejected == last - first, (index, ray_parts[index])
        end = last
    assert end == COUNT, (end, COUNT)
    assert ray_parts == single_parts, (ray_parts, single_parts)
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
