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
from .hashing import config_hash
from .networks import build
from .synth import CHANNELS, FAR_M, open_pairs, stats_from_sums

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
        self.val = []
        for k, a in enumerate(attrs):
            n = a["n_pairs"]
            r = np.random.default_rng([seed, k, 7])
            is_val = np.zeros(n, bool)
            is_val[r.choice(n, max(1, int(round(val_fraction * n))) if n > 1 else 0, replace=False)] = True
            self.val.append(is_val)
        # read block: a whole shard file (or chunk, for unsharded stores)
        self.chunk = [(g["label"].shards or g["label"].chunks)[0] for g in self.groups]

    @property
    def n_train(self) -> int:
        return int(sum((~v).sum() for v in self.val))

    @property
    def n_val(self) -> int:
        return int(sum(v.sum() for v in self.val))

    def _blocks(self):
        return [(k, c) for k, g in enumerate(self.groups) for c in range(-(-g["label"].shape[0] // self.chunk[k]))]

    def _read(self, k, c, split):
        g, P = self.groups[k], self.chunk[k]
        sl = slice(c * P, min((c + 1) * P, g["label"].shape[0]))
        keep = self.val[k][sl] if split == "val" else ~self.val[k][sl]
        if not keep.any():
            return None
        return {name: g[name][sl][keep] for name in ("rgb_a", "depth_a", "rgb_b", "depth_b", "label", "dropout")}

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
def _evaluate(net, data, mean, std, device, batch_size):
    net.eval()
    total, n = 0.0, 0
    with torch.no_grad():
        for b in data.batches("val", batch_size):
            xa, xb, y = to_tensors(b, mean, std, device)
            total += float(torch.nn.functional.mse_loss(net(xa, xb), y, reduction="sum")) / 6.0
            n += len(y)
    return total / max(1, n)


def train_model(stores, out_dir, network: dict, epochs: int, batch_size: int = 64, lr: float = 1e-3,
                weight_decay: float = 1e-6, val_fraction: float = 0.1, seed: int = 0, max_pairs_per_epoch=None,
                checkpoint_dir=None, device: str = "auto", curve_png=None, log=None, stop_after_epoch=None) -> dict:
    """Train ``network`` (:func:`sixdof.networks.build` spec, its ``input_px`` the stores' crop size)
    on the pair ``stores``; keep the best epoch by validation loss; save it to ``out_dir``.
    ``checkpoint_dir`` holds the resumable state; ``stop_after_epoch`` ends the run early (for
    tests of resumption) without writing the model. Returns the training summary."""
    dev = select_device(device)
    data = PairData(stores, val_fraction, seed)
    network = {**network, "input_px": data.crop_px}
    config = {"stores": data.paths, "network": network, "epochs": epochs, "batch_size": batch_size, "lr": lr,
              "weight_decay": weight_decay, "val_fraction": val_fraction, "seed": seed,
              "max_pairs_per_epoch": max_pairs_per_epoch}
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True, warn_only=True)
    net = build(network).to(dev)
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=weight_decay)
    history, start, best = [], 0, {"val_loss": float("inf"), "epoch": -1, "state": None}
    ckpt = Path(checkpoint_dir) / "checkpoint.pt" if checkpoint_dir else None
    if ckpt is not None and ckpt.is_file():
        state = torch.load(ckpt, map_location=dev, weights_only=True)  # tensors and plain data only
        if state.get("config_hash") == config_hash(config):
            net.load_state_dict(state["model"])
            opt.load_state_dict(state["optimizer"])
            torch.set_rng_state(state["torch_rng"])
            history, start = json.loads(state["history"]), int(state["epoch"]) + 1
            best = {"val_loss": float(state["best_val_loss"]), "epoch": int(state["best_epoch"]), "state": state["best_model"]}
            if log:
                log.info("resumed from %s after epoch %d", ckpt, start - 1)
        elif log:
            log.info("ignoring %s: it belongs to another training configuration", ckpt)
    from tqdm import tqdm

    for epoch in range(start, epochs):
        net.train()
        rng = np.random.default_rng([seed, epoch])
        t0, total, n = time.perf_counter(), 0.0, 0
        bar = tqdm(data.batches("train", batch_size, rng, max_pairs_per_epoch), desc=f"epoch {epoch + 1}/{epochs}",
                   unit="batch", mininterval=5.0, file=None)
        for b in bar:
            xa, xb, y = to_tensors(b, data.mean, data.std, dev)
            loss = torch.nn.functional.mse_loss(net(xa, xb), y)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(y)
            n += len(y)
        train_s = time.perf_counter() - t0
        val = _evaluate(net, data, data.mean, data.std, dev, batch_size)
        history.append({"epoch": epoch, "train_loss": total / max(1, n), "val_loss": val, "pairs": n,
                        "train_s": train_s, "samples_per_s": n / max(train_s, 1e-9)})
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
                            "history": json.dumps(history), "best_val_loss": best["val_loss"],
                            "best_epoch": best["epoch"], "best_model": best["state"]}, tmp)
        if stop_after_epoch is not None and epoch >= stop_after_epoch:
            return {"stopped_after_epoch": epoch, "history": history}
    net.load_state_dict(best["state"])
    summary = {"epochs": epochs, "best_epoch": best["epoch"], "best_val_loss": best["val_loss"], "history": history,
               "n_train": data.n_train, "n_val": data.n_val, "device": str(dev), "threads": torch.get_num_threads()}
    meta = {"network": network, "mean": data.mean.tolist(), "std": data.std.tolist(), "channels": list(CHANNELS),
            "far_m": FAR_M, "dt_m": data.spec["dt_m"], "dr_deg": data.spec["dr_deg"], "sampler": data.spec["sampler"],
            "margin": data.spec["margin"], "crop_px": data.crop_px, "objects": data.objects, "training": config | summary}
    save_model(out_dir, net, meta)
    if curve_png:
        plot_curve(history, curve_png, title=Path(out_dir).name)
    return summary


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


# -------------------------------------------------------------------------------- the plan
def dataset_name(object_id: str, sampler: str, dt_mm: int, dr_deg: int) -> str:
    """``<object>-<sampler>-dt<mm>-dr<deg>``: one pair store per object and sampling setting."""
    return f"{object_id}-{sampler}-dt{int(dt_mm)}-dr{int(dr_deg)}"


def parse_dataset_name(name: str) -> dict:
    try:
        obj, sampler, dt, dr = name.split("-")
        return {"object": obj, "sampler": sampler, "dt_mm": int(dt[2:]), "dr_deg": int(dr[2:])}
    except ValueError:
        raise ValueError(f"{name!r} is not a dataset name <object>-<sampler>-dt<mm>-dr<deg>") from None


def dataset_spec(name: str, synth_cfg: dict) -> dict:
    """The :class:`sixdof.synth.PairSpec` fields of one pair store: its name fixes the sampler,
    Dt (mm in the name, metres here) and Dr; the ``synth`` config section the rest."""
    from .geometry import mm_to_m

    d, s = parse_dataset_name(name), synth_cfg
    return {"crop_px": s["crop_px"], "dt_m": mm_to_m(d["dt_mm"]), "dr_deg": float(d["dr_deg"]), "sampler": d["sampler"],
            "margin": s["margin"], "radius_m": list(s["radius_m"]), "augment": dict(s["augment"])}


def model_plan(models_cfg: dict, synth_cfg: dict, train_cfg: dict, benchmark: list, others: list) -> dict:
    """Every model to train: name -> ``{"datasets": [...], "network": {...}, "lr": ..., "role": ...}``.

    - ``specific_<o>``: object o alone (the paper's object-specific networks);
    - ``multi``: the benchmark objects and the others; ``generic``: the others only;
    - ``loo_<o>``: every object except o (leave-one-out generic);
    - ``sweep_dt<mm>_dr<deg>_<o>``: Table 2, Dt and Dr varied one at a time, the other at its
      lowest value;
    - ``garon2017_<o>``: the 2017 network and sampler.
    Models share per-object stores, so adding an object reruns only the models that see it."""
    s = synth_cfg
    base = (s["sampler"], s["dt_mm"], s["dr_deg"])
    net = {"architecture": train_cfg["architecture"], "width": train_cfg["width"]}
    plan = {}

    def add(name, objects, setting=base, network=net, lr=train_cfg["lr"], role=""):
        plan[name] = {"datasets": [dataset_name(o, *setting) for o in objects], "network": dict(network), "lr": lr,
                      "role": role, "objects": list(objects)}

    if models_cfg["specific"]:
        for o in benchmark:
            add(f"specific_{o}", [o], role="specific")
    if models_cfg["multi"]:
        add("multi", benchmark + others, role="multi")
    if models_cfg["generic"] and others:
        add("generic", others, role="generic")
    if models_cfg["loo"]:
        for o in benchmark:
            add(f"loo_{o}", [x for x in benchmark + others if x != o], role="loo")
    sw = models_cfg.get("sweep") or {}
    sweep_objects = benchmark if sw.get("objects") == "benchmark" else list(sw.get("objects") or [])
    unknown = sorted(set(sweep_objects) - set(benchmark + others))
    if unknown:
        raise ValueError(f"models.sweep.objects: {unknown} are not selected objects of this config")
    if sweep_objects:
        dts, drs = sorted(sw["dt_mm"]), sorted(sw["dr_deg"])
        settings = sorted({(dt, drs[0]) for dt in dts} | {(dts[0], dr) for dr in drs})
        for o in sweep_objects:
            for dt, dr in settings:
                add(f"sweep_dt{dt}_dr{dr}_{o}", [o], (s["sampler"], dt, dr), role="sweep")
    g17 = models_cfg.get("garon2017") or {}
    if g17.get("enabled", True):
        for o in benchmark:
            add(f"garon2017_{o}", [o], (g17["sampler"], g17["dt_mm"], g17["dr_deg"]),
                {"architecture": "garon2017", "width": g17["width"]}, g17["lr"], role="garon2017")
    return plan


def datasets_of(plan: dict) -> list:
    return sorted({d for m in plan.values() for d in m["datasets"]})
