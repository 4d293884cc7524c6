#!/usr/bin/env python3
"""Run one `streetlife batch` on a Ray cluster: the folder split into N shares
(`streetlife batch --shard K/N`), each share a Ray task that runs the `streetlife` binary on
its worker, then the shares' reports merged (`streetlife batch --merge-shards N`) into the one
report.json, report.md and contact sheet a single batch would have written.

    scripts/ray_batch.sh PHOTOS OUT --shards N [--address ADDR] [--streetlife PATH]
                         [--retries R] [--jobs J] [-- record options]

PHOTOS and OUT must be reachable at the same paths from every worker (a shared file system),
and so must the binary (`--streetlife`, default: the project's release build). A task whose
worker dies (a machine lost, a process killed) is run again by Ray, up to --retries times; its
rerun skips the share's complete recordings and redoes the rest (a killed share's recordings
die with it: nothing half-written is left, see src/app/batch.rs). A photo that fails is not
retried: it is reported, as one batch reports it. Each attempt is logged to
OUT/shards/K-of-N.attempts, so the driver says which shares were retried.
"""

import argparse
import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import ray

PR_SET_PDEATHSIG = 1


class ShareKilled(Exception):
    """The share's batch process was killed (not a photo failing): worth another attempt."""


def die_with_worker():
    """The batch dies with the worker that started it (SIGKILL on the parent's death), so a
    retried share never races a leftover of its earlier attempt."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def run_share(exe, photos, out, k, n, jobs, record_args):
    attempts = Path(out) / "shards" / f"{k}-of-{n}.attempts"
    attempts.parent.mkdir(parents=True, exist_ok=True)
    with open(attempts, "a") as f:
        f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {socket.gethostname()} pid {os.getpid()}\n")
    cmd = [exe, "batch", photos, "-o", out, "--shard", f"{k}/{n}", "--jobs", str(jobs),
           *record_args]
    p = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True, preexec_fn=die_with_worker)
    if p.returncode < 0:
        raise ShareKilled(f"share {k}/{n}: batch killed by signal {-p.returncode}")
    # Exit 1 means some photo failed, which the share's report says; anything else is the
    # batch itself refusing (bad options): the same for every share.
    return {"share": k, "rc": p.returncode, "tail": p.stdout[-3000:]}


def default_exe():
    root = Path(__file__).resolve().parent.parent
    target = Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    return str(target / "release" / "streetlife")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("photos", help="the folder of photos and panoramas (shared file system)")
    ap.add_argument("out", help="the output folder (shared file system)")
    ap.add_argument("--shards", type=int, required=True, help="shares to split the folder into")
    ap.add_argument("--address", default="auto", help="the Ray cluster (default: the running one)")
    ap.add_argument("--streetlife", default=default_exe(), help="the binary on every worker")
    ap.add_argument("--retries", type=int, default=3, help="attempts after a worker dies")
    ap.add_argument("--jobs", type=int, default=1, help="photos a share records at once")
    ap.add_argument("--cpus-per-share", type=float, default=1.0)
    ap.epilog = "After --: options for every `streetlife record` (not -o or --force)."
    argv = sys.argv[1:]
    cut = argv.index("--") if "--" in argv else len(argv)
    args = ap.parse_args(argv[:cut])
    record = argv[cut + 1:]
    photos, out = str(Path(args.photos).resolve()), str(Path(args.out).resolve())
    if args.shards < 1:
        sys.exit(f"--shards {args.shards}: give at least 1")
    if not Path(photos).is_dir():
        sys.exit(f"{photos}: not a folder of photos")
    if not os.access(args.streetlife, os.X_OK):
        sys.exit(f"{args.streetlife}: no streetlife binary there (cargo build --release, or "
                 "give --streetlife PATH, the same on every worker)")
    Path(out).mkdir(parents=True, exist_ok=True)

    ray.init(address=args.address, logging_level="WARNING", log_to_driver=False)
    task = ray.remote(run_share).options(num_cpus=args.cpus_per_share,
                                         max_retries=args.retries,
                                         retry_exceptions=[ShareKilled])
    n = args.shards
    pending = {task.remote(args.streetlife, photos, out, k, n, args.jobs, record): k
               for k in range(1, n + 1)}
    started = time.time()
    failed_shares = []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        k = pending.pop(ready[0])
        try:
            r = ray.get(ready[0])
            what = "done" if r["rc"] == 0 else "done, with failed photos (see the report)"
        except Exception as e:  # retries exhausted: the merge reports its photos as failed
            failed_shares.append(k)
            what = f"FAILED after {args.retries} retries: {str(e).splitlines()[0]}"
        print(f"[{n - len(pending)}/{n}] share {k}/{n} {what} ({time.time() - started:.0f} s)",
              flush=True)
    for k in range(1, n + 1):
        a = Path(out) / "shards" / f"{k}-of-{n}.attempts"
        tries = len(a.read_text().splitlines()) if a.exists() else 0
        if tries > 1:
            print(f"share {k}/{n} ran {tries} times (its worker died {tries - 1} times)")
    merge = subprocess.run([args.streetlife, "batch", photos, "-o", out, "--merge-shards", str(n)],
                           stdin=subprocess.DEVNULL)
    sys.exit(1 if failed_shares else merge.returncode)


if __name__ == "__main__":
    main()
