"""Training of the pose-change networks on synthetic pair stores, and the saved-model format.

Loss: MSE between the predicted and true normalised pose change (:func:`sixdof.synth.encode_labels`).
Adam (learning rate, weight decay from the config). A fixed validation split of every store
(``val_fraction`` of its pairs, drawn from the seed) picks the best epoch. Inputs are normalised per
channel with the exact mean and std of the training stores' pixels; a pair's modality dropout
(RGB or depth of the observation) zeroes those normalised channels.

Determinism and resumption: epoch e visits the pairs in the order drawn from
``default_rng([seed, e])``, torch draws (dropout) continue from the state saved at the end of the
previous epoch, and the checkpoint (weights, optimiser, torch RNG, history) is written atomically
after every epoch to a folder outside the model's output, so that a killed job resumes where it
stopped and ends exactly as an uninterrupted one would.

A saved model is a folder: ``model.safetensors`` (weights and batch-norm statistics, no pickled
code) and ``model.json`` (architecture, input size, width, normalisation, Dt/Dr, sampler, crop
margin, the objects it has seen, the training summary); see :func:`save_model`, :func:`load_model`.
"""
from __future__ import annotations

import json
import queue
import threading
import time
from pathlib import Path

import numpy as np
import torch

from . import atomic
from .closed_loop import validation_mask
from .geometry import mm_to_m
from .hashing import config_hash
from .networks import build
from .synth import CHANNELS, FAR_M, HandSprites, hold_batch, occlude_batch, open_pairs, stats_from_sums

MODEL_FORMAT = "sixdof-model"
MODEL_FORMAT_VERSION = 1


def select_device(prefer: str = "auto") -> torch.device:
    """CUDA when present (or asked for), else the CPU."""
    if prefer == "cpu" or (prefer == "auto" and not torch.cuda.is_available()):
        return torch.device("cpu")
    if not torch.cuda.is_available():
        raise RuntimeError("device 'cuda' asked for, but torch sees no CUDA device")
    return torch.device("cuda")


# -------------------------------------------------------------------------------- data
class PairData:
    """Several pair stores seen as one dataset, read chunk by chunk (the paper's 200k pairs per
    object do not fit in memory). ``val_fraction`` of each store's pairs, drawn from ``seed``,
    form the validation split."""

    def __init__(self, stores, val_fraction: float = 0.1, seed: int = 0):
        self.groups = [open_pairs(s) for s in stores]
        self.paths = [str(s) for s in stores]
        attrs = [dict(g.attrs) for g in self.groups]
        sizes = {a["spec"]["crop_px"] for a in attrs}
        if len(sizes) != 1:
            raise ValueError(f"pair stores with different crop sizes {sorted(sizes)}: {self.paths}")
        self.crop_px = sizes.pop()
        for key in ("dt_m", "dr_deg", "sampler", "margin"):
            vals = {a["spec"][key] for a in attrs}
            if len(vals) != 1:
                raise ValueError(f"pair stores disagree on {key} ({sorted(map(str, vals))}): {self.paths}")
        self.spec = attrs[0]["spec"]
        self.objects = sorted({a["object"] for a in attrs})
        self.mean, self.std = stats_from_sums(sum(np.asarray(a["channel_sums"]) for a in attrs))
        self.val = [validation_mask(a["n_pairs"], seed, k, val_fraction) for k, a in enumerate(attrs)]
        # read block: a whole shard file (or chunk, for unsharded stores)
        self.chunk = [(g["label"].shards or g["label"].chunks)[0] for g in self.groups]

    @property
    def n_train(self) -> int:
        return int(sum((~v).sum() for v in self.val))

    @property
    def n_val(self) -> int:
        return int(sum(v.sum() for v in self.val))

    def steps_per_epoch(self, batch_size: int, max_pairs: int | None = None) -> int:
        """About how many optimiser steps one training epoch takes (for the learning-rate
        schedule): :math:`\\lceil \\min(n_{train}, max) / batch \\rceil`."""
        n = self.n_train if max_pairs is None else min(self.n_train, int(max_pairs))
        return max(1, -(-n // int(batch_size)))

    def _blocks(self):
        return [(k, c) for k, g in enumerate(self.groups) for c in range(-(-g["label"].shape[0] // self.chunk[k]))]

    def _read(self, k, c, split):
        g, P = self.groups[k], self.chunk[k]
        sl = slice(c * P, min((c + 1) * P, g["label"].shape[0]))
        keep = self.val[k][sl] if split == "val" else ~self.val[k][sl]
        if not keep.any():
            return None
        names = ("rgb_a", "depth_a", "rgb_b", "depth_b", "label", "dropout") + (("mask_b",) if "mask_b" in g else ())
        return {name: g[name][sl][keep] for name in names}

    def batches(self, split: str, batch_size: int, rng=None, max_pairs: int | None = None, group_chunks: int = 8):
        """Yield numpy batches. ``train``: blocks in a random order, shuffled within groups of
        ``group_chunks`` chunks, at most ``max_pairs`` pairs; ``val``: every validation pair in
        store order. Reading runs one group ahead in a thread."""
        blocks = self._blocks()
        if split == "train":
            blocks = [blocks[i] for i in rng.permutation(len(blocks))]
        groups = [blocks[i:i + group_chunks] for i in range(0, len(blocks), group_chunks)]
        q: queue.Queue = queue.Queue(maxsize=1)
        stop = threading.Event()

        def put(item):
            while not stop.is_set():
                try:
                    q.put(item, timeout=0.1)
                    return
                except queue.Full:
                    pass

        def reader():
            try:
                for grp in groups:
                    if stop.is_set():
                        return
                    parts = [p for p in (self._read(k, c, split) for k, c in grp) if p is not None]
                    put({n: np.concatenate([p[n] for p in parts]) for n in parts[0]} if parts else None)
                put(StopIteration)
            except BaseException as exc:  # hand the error to the consumer
                put(exc)

        threading.Thread(target=reader, daemon=True).start()
        seen = 0
        try:
            while True:
                data = q.get()
                if data is StopIteration:
                    return
                if isinstance(data, BaseException):
                    raise data
                if data is None:
                    continue
                n = len(data["label"])
                order = rng.permutation(n) if split == "train" else np.arange(n)
                for i in range(0, n, batch_size):
                    idx = order[i:i + batch_size]
                    if max_pairs is not None and seen >= max_pairs:
                        return
                    if split == "train" and len(idx) < 2:
                        continue  # batch norm needs two samples
                    seen += len(idx)
                    yield {k: v[idx] for k, v in data.items()}
        finally:
            stop.set()  # the reader gives up its pending put within 0.1 s and ends


def input_tensors(rgb_a, depth_a, rgb_b, depth_b, mean, std, device):
    """The network's two normalised inputs ``(x_pred, x_obs)`` of a batch of image pairs at
    inference (no label, no modality dropout): :func:`to_tensors` without the training fields."""
    n = len(rgb_a)
    batch = {"rgb_a": rgb_a, "depth_a": depth_a, "rgb_b": rgb_b, "depth_b": depth_b,
             "label": np.zeros((n, 6), np.float32), "dropout": np.zeros(n, np.uint8)}
    xa, xb, _ = to_tensors(batch, mean, std, device)
    return xa, xb


def to_tensors(batch, mean, std, device):
    """``(x_pred, x_obs, y)`` float tensors: channels (RGB in 8-bit levels, depth in relative
    metres) normalised by ``(x - mean) / std``; dropped modalities zeroed after normalisation."""
    m = torch.as_tensor(np.asarray(mean, np.float32)).view(1, 8, 1, 1)
    s = torch.as_tensor(np.asarray(std, np.float32)).view(1, 8, 1, 1)

    def stream(rgb, depth):
        return torch.cat([torch.from_numpy(np.ascontiguousarray(rgb)).permute(0, 3, 1, 2).float(),
                          torch.from_numpy(np.asarray(depth, np.float32))[:, None]], 1)

    x = torch.cat([stream(batch["rgb_a"], batch["depth_a"]), stream(batch["rgb_b"], batch["depth_b"])], 1)
    x = (x - m) / s
    drop = torch.from_numpy(np.asarray(batch["dropout"]).astype(np.int64))
    x[drop == 1, 4:7] = 0.0
    x[drop == 2, 7] = 0.0
    y = torch.from_numpy(np.asarray(batch["label"], np.float32))
    return x[:, :4].to(device), x[:, 4:].to(device), y.to(device)


# -------------------------------------------------------------------------------- models
def save_model(out_dir, net, meta: dict) -> None:
    """Write ``model.safetensors`` and ``model.json`` into ``out_dir`` (atomically, as a folder)."""
    from safetensors.torch import save_file

    with atomic.atomic_path(out_dir) as tmp:
        tmp.mkdir(parents=True)
        state = {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}
        save_file(state, str(tmp / "model.safetensors"))
        atomic.write_text(tmp / "model.json", json.dumps({"format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
                                                          **meta}, indent=2))


def load_model(model_dir, device="cpu"):
    """``(network in eval mode, metadata)`` of a saved model; only tensors are read (safetensors),
    never pickled code. Raises ``ValueError`` naming the file and the problem."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    model_dir = Path(model_dir)
    meta_path, w_path = model_dir / "model.json", model_dir / "model.safetensors"
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{meta_path}: unreadable model description ({exc})") from None
    if meta.get("format") != MODEL_FORMAT:
        raise ValueError(f"{meta_path}: format {meta.get('format')!r}, expected {MODEL_FORMAT!r}")
    for key in ("network", "mean", "std", "dt_m", "dr_deg", "objects"):
        if key not in meta:
            raise ValueError(f"{meta_path}: the field {key!r} is missing")
    net = build(meta["network"])
    try:
        state = load_file(str(w_path))
    except (OSError, SafetensorError) as exc:
        raise ValueError(f"{w_path}: unreadable weights ({exc})") from None
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        raise ValueError(f"{w_path}: weights do not match the {meta['network']} network ({str(exc).splitlines()[0]})") from None
    return net.to(device).eval(), meta


# -------------------------------------------------------------------------------- train
OUTPUTS = ("tx", "ty", "tz", "rx", "ry", "rz")


def _evaluate(net, data, mean, std, device, batch_size):
    """Validation loss (MSE over the 6 normalised outputs) and the Pearson correlation of each
    output (:data:`OUTPUTS`) between prediction and label over the validation split."""
    net.eval()
    preds, labels = [], []
    with torch.no_grad():
        for b in data.batches("val", batch_size):
            xa, xb, y = to_tensors(b, mean, std, device)
            preds.append(net(xa, xb).cpu().numpy())
            labels.append(y.cpu().numpy())
    if not preds:
        return float("nan"), {k: float("nan") for k in OUTPUTS}
    P, Y = np.concatenate(preds).astype(np.float64), np.concatenate(labels).astype(np.float64)
    return float(np.mean((P - Y) ** 2)), output_correlations(P, Y)


def output_correlations(pred, label) -> dict:
    """Pearson correlation per output, :math:`\\rho_k = cov(p_k, y_k) / (\\sigma_{p_k} \\sigma_{y_k})`
    (NaN where either side is constant)."""
    P, Y = np.asarray(pred, np.float64), np.asarray(label, np.float64)
    out = {}
    for k, name in enumerate(OUTPUTS):
        p, y = P[:, k] - P[:, k].mean(), Y[:, k] - Y[:, k].mean()
        den = np.sqrt((p * p).sum() * (y * y).sum())
        out[name] = float((p * y).sum() / den) if den > 0 else float("nan")
    return out


def learning_rate(step: int, total_steps: int, lr: float, schedule: str = "cosine", warmup: float = 0.02) -> float:
    """The learning rate of optimiser step ``step`` (0-based) of ``total_steps``: ``constant``, or
    ``cosine``: a linear warm-up over the first ``warmup`` share of the steps, then
    :math:`lr \\cdot (1 + \\cos(\\pi\\,t)) / 2` with :math:`t` the share of the remaining steps done
    (down to 0 at the last step)."""
    if schedule == "constant" or total_steps <= 1:
        return float(lr)
    if schedule != "cosine":
        raise ValueError(f"unknown learning-rate schedule {schedule!r}; choose constant or cosine")
    w = max(1, int(round(warmup * total_steps)))
    if step < w:
        return float(lr) * (step + 1) / w
    t = min(1.0, (step - w) / max(1, total_steps - w - 1))
    return float(lr) * 0.5 * (1.0 + float(np.cos(np.pi * t)))


def training_config(stores, pairs, network, epochs, batch_size, lr, weight_decay, val_fraction, seed,
                    max_pairs_per_epoch, lr_schedule, occluder=None, hands=None) -> dict:
    """What a training run depends on, as hashed into its checkpoints and ``model.json``
    (``training.config_hash``): the store paths and the recipe of each store (``pairs``: object,
    n_pairs, seed, :class:`sixdof.synth.PairSpec` fields), the network with its input size, and
    every optimisation setting. ``occluder`` (the training-time edge occluder) and ``hands`` (the
    training-time holding hands, :func:`train_model`) enter only when used, so that a run without
    them keeps the hash it had before the settings existed (the committed pretrained model's)."""
    cfg = {"stores": [str(x) for x in stores], "pairs": pairs, "network": network, "epochs": epochs,
           "batch_size": batch_size, "lr": lr, "weight_decay": weight_decay, "val_fraction": val_fraction, "seed": seed,
           "max_pairs_per_epoch": max_pairs_per_epoch, "lr_schedule": lr_schedule}
    if occluder and occluder.get("probability", 0) > 0:
        cfg["occluder"] = dict(occluder)
    if hands and hands.get("probability", 0) > 0:
        cfg["hands"] = dict(hands)
    return cfg


def planned_training_config(config: dict, model: str) -> dict:
    """:func:`training_config` of model ``model`` as the workflow runs it from a validated
    workflow ``config`` (schema defaults filled in), without reading any store: the same stores,
    seeds (:func:`sixdof.hashing.derive_seed` of ``synth:<dataset>`` and ``train:<model>``) and
    settings as the rules pass (rules/synth.smk, rules/train.smk). For checking a committed model's
    provenance against the config that makes it."""
    from .hashing import derive_seed
    from .objects import read_objects_sheet, select_objects
    from .plan import dataset_spec, model_plan, parse_dataset_name

    sheet = read_objects_sheet(config["objects_sheet"])
    bench = select_objects(sheet, "benchmark", config["objects"]["benchmark"])
    others = select_objects(sheet, "other", config["objects"]["other"])
    plan = model_plan(config["models"], config["synth"], config["train"], bench, others)
    m, t = plan[model], config["train"]
    pairs = [{"object": parse_dataset_name(d)["object"], "n_pairs": config["synth"]["pairs_per_object"],
              "seed": derive_seed(config["seed"], f"synth:{d}"), "spec": dataset_spec(d, config["synth"])}
             for d in m["datasets"]]
    network = {**m["network"], "input_px": config["synth"]["crop_px"]}
    return training_config([f"results/synth/{d}.zarr" for d in m["datasets"]], pairs, network, t["epochs"],
                           t["batch_size"], m["lr"], t["weight_decay"], t["val_fraction"],
                           derive_seed(config["seed"], f"train:{model}"), m["max_pairs_per_epoch"], t["lr_schedule"],
                           m.get("occluder"), m.get("hands"))


def train_model(stores, out_dir, network: dict, epochs: int, batch_size: int = 64, lr: float = 1e-3,
                weight_decay: float = 1e-6, val_fraction: float = 0.1, seed: int = 0, max_pairs_per_epoch=None,
                checkpoint_dir=None, device: str = "auto", curve_png=None, log=None, stop_after_epoch=None,
                lr_schedule: str = "cosine", init_model=None, occluder=None, hands=None) -> dict:
    """Train ``network`` (:func:`sixdof.networks.build` spec, its ``input_px`` the stores' crop size)
    on the pair ``stores``; keep the best epoch by validation loss; save it to ``out_dir``.
    ``checkpoint_dir`` holds the resumable state; ``stop_after_epoch`` ends the run early (for
    tests of resumption) without writing the model. The learning rate follows
    :func:`learning_rate` per optimiser step over ``epochs`` epochs of the steps one epoch takes.
    ``init_model``: a saved model (:func:`load_model`) of the same network to start from (fine-tuning);
    its input normalisation is kept. ``occluder``: ``{"probability", "max_fraction"}`` of the
    training-time straight-edged occluder on image B (:func:`sixdof.synth.occlude_batch`, drawn
    from ``default_rng([seed, epoch, 1])``; validation pairs are never occluded), or None.
    ``hands``: ``{"bank", "probability", "palm_mm"}``, a holding hand from the sprite bank file
    ``bank`` (:func:`sixdof.synth.hand_sprite_bank`) pasted on image B of ``probability`` of the
    training pairs, its palm ``U(palm_mm)`` in front of the object (:func:`sixdof.synth.hold_batch`,
    drawn from ``default_rng([seed, epoch, 2])``, pasted after the occluder), or None.
    Returns the training summary."""
    dev = select_device(device)
    data = PairData(stores, val_fraction, seed)
    network = {**network, "input_px": data.crop_px}
    pairs = [{k: dict(g.attrs)[k] for k in ("object", "n_pairs", "seed", "spec")} for g in data.groups]
    config = training_config(data.paths, pairs, network, epochs, batch_size, lr, weight_decay, val_fraction, seed,
                             max_pairs_per_epoch, lr_schedule, occluder, hands)
    occluder, hands = config.get("occluder"), config.get("hands")
    bank = HandSprites.load(hands["bank"]) if hands else None
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
    net = build(network).to(dev)
    mean, std = data.mean, data.std
    if init_model is not None:
        init_net, init_meta = load_model(init_model)
        if init_meta["network"] != network:
            raise ValueError(f"{init_model}: its network {init_meta['network']} is not the one to train ({network})")
        net.load_state_dict(init_net.state_dict())
        mean, std = np.asarray(init_meta["mean"]), np.asarray(init_meta["std"])  # the inputs it learnt on
        config["init"] = {"model": str(init_model), "config_hash": init_meta.get("training", {}).get("config_hash"),
                          "samples_seen": init_meta.get("training", {}).get("samples_seen")}
    steps_per_epoch = data.steps_per_epoch(batch_size, max_pairs_per_epoch)
    total_steps = epochs * steps_per_epoch
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=weight_decay)
    history, start, step, best = [], 0, 0, {"val_loss": float("inf"), "epoch": -1, "state": None}
    ckpt = Path(checkpoint_dir) / "checkpoint.pt" if checkpoint_dir else None
    if ckpt is not None and ckpt.is_file():
        state = torch.load(ckpt, map_location=dev, weights_only=True)  # tensors and plain data only
        if state.get("config_hash") == config_hash(config):
            net.load_state_dict(state["model"])
            opt.load_state_dict(state["optimizer"])
            torch.set_rng_state(state["torch_rng"])
            history, start, step = json.loads(state["history"]), int(state["epoch"]) + 1, int(state["step"])
            best = {"val_loss": float(state["best_val_loss"]), "epoch": int(state["best_epoch"]), "state": state["best_model"]}
            if log:
                log.info("resumed from %s after epoch %d", ckpt, start - 1)
        elif log:
            log.info("ignoring %s: it belongs to another training configuration", ckpt)
    from tqdm import tqdm

    for epoch in range(start, epochs):
        net.train()
        rng = np.random.default_rng([seed, epoch])
        occ_rng = np.random.default_rng([seed, epoch, 1])
        hand_rng = np.random.default_rng([seed, epoch, 2])
        t0, total, n = time.perf_counter(), 0.0, 0
        bar = tqdm(data.batches("train", batch_size, rng, max_pairs_per_epoch), desc=f"epoch {epoch + 1}/{epochs}",
                   unit="batch", mininterval=5.0, file=None)
        for b in bar:
            for group in opt.param_groups:
                group["lr"] = learning_rate(step, total_steps, lr, lr_schedule)
            step += 1
            if occluder:
                if "mask_b" not in b:
                    raise ValueError(f"train.finetune_occluder needs the object masks of pair format 2: {data.paths}")
                occlude_batch(occ_rng, b, occluder["probability"], occluder["max_fraction"])
            if hands:
                hold_batch(hand_rng, b, bank, hands["probability"], mm_to_m(np.asarray(hands["palm_mm"], float)))
            xa, xb, y = to_tensors(b, mean, std, dev)
            loss = torch.nn.functional.mse_loss(net(xa, xb), y)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(y)
            n += len(y)
        train_s = time.perf_counter() - t0
        val, corr = _evaluate(net, data, mean, std, dev, batch_size)
        history.append({"epoch": epoch, "train_loss": total / max(1, n), "val_loss": val, "pairs": n,
                        "train_s": train_s, "samples_per_s": n / max(train_s, 1e-9), "lr_end": learning_rate(step - 1, total_steps, lr, lr_schedule),
                        "val_correlation": corr})
        if log:
            log.info("epoch %d: train %.4f, val %.4f, %.0f samples/s", epoch, history[-1]["train_loss"], val,
                     history[-1]["samples_per_s"])
        if val < best["val_loss"]:
            best = {"val_loss": val, "epoch": epoch, "state": {k: v.detach().clone() for k, v in net.state_dict().items()}}
        if ckpt is not None:
            ckpt.parent.mkdir(parents=True, exist_ok=True)
            with atomic.atomic_path(ckpt) as tmp:
                torch.save({"config_hash": config_hash(config), "epoch": epoch, "model": net.state_dict(),
                            "optimizer": opt.state_dict(), "torch_rng": torch.get_rng_state(),
                            "history": json.dumps(history), "best_val_loss": best["val_loss"], "step": step,
                            "best_epoch": best["epoch"], "best_model": best["state"]}, tmp)
        if stop_after_epoch is not None and epoch >= stop_after_epoch:
            return {"stopped_after_epoch": epoch, "history": history}
    net.load_state_dict(best["state"])
    summary = {"epochs": epochs, "best_epoch": best["epoch"], "best_val_loss": best["val_loss"], "history": history,
               "val_correlation": history[best["epoch"]]["val_correlation"], "config_hash": config_hash(config),
               "samples_seen": int(sum(h["pairs"] for h in history)), "n_train": data.n_train, "n_val": data.n_val,
               "device": str(dev), "threads": torch.get_num_threads()}
    meta = {"network": network, "mean": np.asarray(mean).tolist(), "std": np.asarray(std).tolist(), "channels": list(CHANNELS),
            "far_m": FAR_M, "dt_m": data.spec["dt_m"], "dr_deg": data.spec["dr_deg"], "sampler": data.spec["sampler"],
            "margin": data.spec["margin"], "crop_px": data.crop_px, "objects": data.objects, "training": config | summary}
    save_model(out_dir, net, meta)
    if curve_png:
        plot_curve(history, curve_png, title=Path(out_dir).name)
    return summary


def models_report(model_dirs: dict, out_csv, out_md):
    """One row per model (``{name: folder}``): how many objects it saw, where it started (``init``), pairs
    seen, best validation loss, the held-out correlation of each output (:data:`OUTPUTS`), and
    training time; CSV and Markdown, written atomically."""
    import pandas as pd

    rows = []
    for name, folder in model_dirs.items():
        meta = json.loads((Path(folder) / "model.json").read_text())
        tr = meta["training"]
        corr = tr.get("val_correlation") or {}
        rows.append({"model": name, "folder": str(folder), "objects": len(meta["objects"]),
                     "init": "pretrained" if tr.get("init") else "scratch",
                     "samples_seen": tr.get("samples_seen", sum(h["pairs"] for h in tr["history"])),
                     "best_val_loss": tr["best_val_loss"], **{k: corr.get(k, float("nan")) for k in OUTPUTS},
                     "train_s": float(sum(h["train_s"] for h in tr["history"]))})
    df = pd.DataFrame(rows)
    atomic.write_text(out_csv, df.to_csv(index=False))
    md = ["# Models", "",
          "Held-out (validation split) Pearson correlation between predicted and true pose change per output, "
          "the best validation loss (MSE of the normalised outputs), the pairs seen in training and where each model "
          "started (sixdof.training).", "",
          "| model | objects | init | samples seen | val loss | " + " | ".join(OUTPUTS) + " | train s |",
          "|---|---:|---|---:|---:|" + "---:|" * len(OUTPUTS) + "---:|"]
    for r in rows:
        md.append(f"| {r['model']} | {r['objects']} | {r['init']} | {r['samples_seen']} | {r['best_val_loss']:.3f} | "
                  + " | ".join(f"{r[k]:.2f}" for k in OUTPUTS) + f" | {r['train_s']:.0f} |")
    atomic.write_text(out_md, "\n".join(md) + "\n")
    return df


def plot_curve(history, out_png, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=100)
    ep = [h["epoch"] + 1 for h in history]
    ax.plot(ep, [h["train_loss"] for h in history], "o-", label="train")
    ax.plot(ep, [h["val_loss"] for h in history], "s-", label="validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalised pose change)")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    with atomic.atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


# ---------------------------------------------------------------------- the pretrained model
PROVENANCE = "provenance.json"


def _repo_relative(path, repo_dir) -> str:
    """``path`` relative to ``repo_dir`` when it lies inside it (Snakemake hands config files
    over as absolute paths), else as given."""
    p, root = Path(path).resolve(), Path(repo_dir).resolve()
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(path)


def export_pretrained(model_dir_in, out_dir, config_files: list, repo_dir=".") -> dict:
    """Copy a trained model to ``out_dir`` with ``provenance.json``: the commit of the code that
    made it (``git rev-parse HEAD`` of ``repo_dir``) and whether the work tree had uncommitted
    changes, the SHA-256 of each config file of the run, and from its ``model.json``: the
    training configuration's hash, samples seen, best validation loss and held-out correlation
    per output. Written atomically."""
    import hashlib
    import shutil
    import subprocess

    src = Path(model_dir_in)
    meta = json.loads((src / "model.json").read_text())
    tr = meta["training"]

    def git(*args):
        return subprocess.run(["git", "-C", str(repo_dir), *args], capture_output=True, text=True, check=True).stdout.strip()

    prov = {"model": src.name, "commit": git("rev-parse", "HEAD"),
            "dirty": bool(git("status", "--porcelain", "--untracked-files=no")),
            "config_files": {_repo_relative(c, repo_dir): hashlib.sha256(Path(c).read_bytes()).hexdigest()
                             for c in config_files},
            "config_hash": tr["config_hash"], "samples_seen": tr["samples_seen"], "best_val_loss": tr["best_val_loss"],
            "val_correlation": tr["val_correlation"], "objects": meta["objects"], "device": tr["device"],
            "train_s": float(sum(h["train_s"] for h in tr["history"]))}
    with atomic.atomic_path(out_dir) as tmp:
        shutil.copytree(src, tmp)
        atomic.write_text(Path(tmp) / PROVENANCE, json.dumps(prov, indent=2))
    return prov


