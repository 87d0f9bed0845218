"""Training throughput of v0 MatchNet, tiny and full size, fp32 and bf16 + channels_last.

    python bench/train.py [--threads 2] [--device cpu] [--accuracy-steps 150]

Prints one JSON object: per variant the training pairs/s of a full optimiser step (forward,
backward, AdamW) on ready batches, seconds per step and the peak resident memory of the
process that ran it (``ru_maxrss``; each variant runs in its own subprocess so the peaks are
its own). With ``--accuracy-steps N`` it also trains the tiny config on synthetic zones for
N steps in fp32 and in bf16 + channels_last and reports both validation AUCs. Not a test:
the figures depend on the machine and on what else runs on it (``loadavg`` is recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VARIANTS = {
    # name: (model preset, batch size, timed steps)
    "v0_tiny": ("v0_tiny", 32, 10),
    "v0_full": ("v0", 8, 2),
}
PRECISIONS = {"fp32": ("none", False), "bf16_channels_last": ("bf16", True)}


def one(
    preset: str, batch: int, steps: int, amp: str, channels_last: bool, device: str, threads: int
) -> dict:
    import torch

    from planet_nn.models.config import preset as model_preset
    from planet_nn.models.registry import build_model
    from planet_nn.train.loop import autocast_context

    if threads:
        torch.set_num_threads(threads)
    dev = torch.device(device)
    cfg = model_preset(preset)
    torch.manual_seed(0)
    model = build_model(cfg).to(dev)
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    h, w = cfg.input_hw
    fmt = torch.channels_last if channels_last else torch.contiguous_format
    batch_d = {
        "query": torch.rand(batch, cfg.in_channels, h, w, device=dev).contiguous(memory_format=fmt),
        "map": torch.rand(batch, cfg.in_channels, h, w, device=dev).contiguous(memory_format=fmt),
        "label": torch.randint(0, 2, (batch,), device=dev),
        "offset_m": torch.zeros(batch, 2, device=dev),
    }
    ctx = autocast_context(dev, amp)

    def step() -> None:
        opt.zero_grad(set_to_none=True)
        with ctx:
            out = model(batch_d["query"], batch_d["map"])
        loss, _ = model.loss({k: v.float() for k, v in out.items()}, batch_d)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        if dev.type == "cuda":
            torch.cuda.synchronize()

    step()  # warm-up (allocations, kernel selection)
    tic = time.perf_counter()
    for _ in range(steps):
        step()
    seconds = time.perf_counter() - tic
    return {
        "pairs_per_s": round(batch * steps / seconds, 2),
        "s_per_step": round(seconds / steps, 4),
        "batch": batch,
        "steps": steps,
        "input_hw": list(cfg.input_hw),
        "depth": cfg.depth,
        "width": cfg.width,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def accuracy(steps: int, threads: int) -> dict:
    """Validation AUC of the tiny v0 config after ``steps`` on synthetic zones, fp32 vs bf16."""
    from planet_nn.config import load_config
    from planet_nn.train.config import RunConfig
    from planet_nn.train.loop import train
    from planet_nn.train.metrics_log import read_jsonl

    result = {}
    repo = Path(__file__).resolve().parents[1]
    for name, (amp, cl) in PRECISIONS.items():
        over = [
            "data.synthetic=true",
            "data.synthetic_locations=256",
            f"train.steps={steps}",
            f"train.val_every={steps}",
            f"train.ckpt_every={steps}",
            "train.progress=false",
            f"train.threads={threads}",
            f"train.amp={amp}",
            f"train.channels_last={str(cl).lower()}",
        ]
        cfg = load_config(RunConfig, repo / "configs/model/v0_tiny.yaml", over)
        with tempfile.TemporaryDirectory() as tmp:
            tic = time.perf_counter()
            train(cfg, Path(tmp) / "run")
            seconds = time.perf_counter() - tic
            val = [r for r in read_jsonl(Path(tmp) / "run" / "metrics.jsonl") if r["split"] == "val"][-1]
        result[name] = {
            "val_auc": round(val["auc"], 4),
            "val_acc": round(val["acc"], 4),
            "train_s": round(seconds, 1),
        }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch's default)")
    parser.add_argument(
        "--accuracy-steps", type=int, default=0, help="also compare fp32/bf16 AUC after N steps"
    )
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma list of " + ",".join(VARIANTS))
    parser.add_argument(
        "--malloc-tuned",
        action="store_true",
        help="run variants with MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=2^40",
    )
    parser.add_argument("--_one", nargs=3, metavar=("VARIANT", "PRECISION", "DEVICE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._one:
        variant, precision, device = args._one
        preset, batch, steps = VARIANTS[variant]
        amp, cl = PRECISIONS[precision]
        print(json.dumps(one(preset, batch, steps, amp, cl, device, args.threads)))
        return
    out: dict = {
        "device": args.device,
        "threads": args.threads or os.cpu_count(),
        "loadavg_start": os.getloadavg(),
    }
    env = {**os.environ}
    if args.malloc_tuned:  # glibc: keep freed pages instead of unmapping them (fewer page faults)
        env.update(MALLOC_MMAP_MAX_="0", MALLOC_TRIM_THRESHOLD_=str(1 << 40))
        out["malloc_tuned"] = True
    for variant in [v for v in args.variants.split(",") if v]:
        for precision in PRECISIONS:
            cmd = [
                sys.executable,
                __file__,
                "--threads",
                str(args.threads),
                "--_one",
                variant,
                precision,
                args.device,
            ]
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
            if proc.returncode != 0:
                out[f"{variant}/{precision}"] = {"error": proc.stderr.strip().splitlines()[-1:]}
                continue
            out[f"{variant}/{precision}"] = json.loads(proc.stdout.strip().splitlines()[-1])
        fp32, bf16 = out.get(f"{variant}/fp32", {}), out.get(f"{variant}/bf16_channels_last", {})
        if "pairs_per_s" in fp32 and "pairs_per_s" in bf16:
            out[f"{variant}/bf16_speedup"] = round(bf16["pairs_per_s"] / fp32["pairs_per_s"], 2)
    if args.accuracy_steps:
        out["accuracy_tiny_synthetic"] = accuracy(args.accuracy_steps, args.threads)
    out["loadavg_end"] = os.getloadavg()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
