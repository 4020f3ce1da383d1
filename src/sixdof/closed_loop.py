"""The deep tracker's closed loop on held-out synthetic pairs, and the number of network iterations
per frame it chooses.

A deep tracker refines its estimate ``k`` times per frame: render at the estimate, predict the
pose change, apply it (:class:`sixdof.trackers.render_compare.DeepTracker`). Whether a second or
third iteration helps depends on the model: where an output is poorly learnt, each iteration adds
its prediction noise again and the error grows with ``k``. The paper does not say how many
iterations it runs (the authors' test loop uses 3), so the tracker measures it, per model and
object, on pairs the model never trained on:

- the pairs: up to ``n_pairs`` pairs of the object's pair store with the model's sampler, Dt and
  Dr (``results/synth/<object>-<sampler>-dt<mm>-dr<deg>.zarr``), taken among those that neither the
  model nor the model it was fine-tuned from saw in training (:func:`held_out_indices`);
- the loop, as the tracker runs it: the estimate starts at pose A of the pair; each iteration
  renders the object at the estimate in the pair's crop window, compares it with the pair's
  observation B (its depth re-referenced to the estimate's depth, as the tracker does), and
  applies the predicted change; with the tracker's pose samples (``evaluate.pose_samples``) it
  does so from each of the K poses about the estimate and takes the mean of the K results; with the
  tracker's depth check (``evaluate.depth_check``) it keeps, of the estimate, the half step and
  the full step, the one whose render fits B's depth best
  (:func:`sixdof.trackers.render_compare.truncated_depth_residual`; B's depth back in metres where
  it was not clipped, a clipped or missing pixel counting the truncation as in the tracker). The
  window stays the one of pose A, where the tracker would move it with the estimate (a few pixels);
- the score of ``k`` iterations: the median over pairs of
  :math:`e_t(k) / \\Delta t + e_R(k) / \\Delta r` (translation error over Dt, geodesic rotation
  error over Dr: the network's own label scales, so that neither unit dominates);
- the choice: the ``k`` in ``1..max_iterations`` of the lowest score; a tie goes to fewer iterations.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import atomic
from .formats import read_json
from .geometry import apply_pose_change, m_to_mm, mean_pose, mm_to_m
from .metrics import rotation_error_deg, translation_error_m
from .synth import (
    FAR_M,
    SYNTH_CAMERA,
    crop_windows,
    decode_labels,
    open_pairs,
    pair_mesh_renderer,
    rendered_image,
    stored_pair_poses,
)


def validation_mask(n_pairs: int, seed: int, store_index: int, val_fraction: float) -> np.ndarray:
    """The validation split of one store of a training run: ``(n_pairs,)`` bool, ``val_fraction``
    of the pairs (rounded, at least one when there are two or more) drawn without replacement from
    ``default_rng([seed, store_index, 7])``, ``store_index`` the store's place in the run's list."""
    is_val = np.zeros(int(n_pairs), bool)
    if n_pairs > 1:
        r = np.random.default_rng([int(seed), int(store_index), 7])
        is_val[r.choice(int(n_pairs), max(1, int(round(val_fraction * n_pairs))), replace=False)] = True
    return is_val


def _same_recipe(a: dict, b: dict) -> bool:
    """Two pair stores draw the same pairs index by index when object, seed and spec agree (the
    pairs of a store do not depend on how many it holds: ``n_pairs`` is left out)."""
    return a["object"] == b["object"] and int(a["seed"]) == int(b["seed"]) and a["spec"] == b["spec"]


def trained_on(training: dict, recipe: dict, n_pairs: int) -> np.ndarray:
    """``(n_pairs,)`` bool: which pairs of a store of ``recipe`` (``object``, ``seed``, ``spec``) the
    training run ``training`` (a ``model.json``'s ``training`` section) used for training, given
    that it drew each store's validation split with :func:`validation_mask`."""
    seen = np.zeros(int(n_pairs), bool)
    for k, p in enumerate(training.get("pairs", [])):
        if _same_recipe(p, recipe):
            m = min(int(p["n_pairs"]), int(n_pairs))
            seen[:m] |= ~validation_mask(p["n_pairs"], training["seed"], k, training["val_fraction"])[:m]
    return seen


def held_out_indices(meta: dict, store_attrs: dict, init_meta: dict | None = None) -> np.ndarray:
    """Indices of the pairs of a store (its ``attrs``) that the model (``meta``, its ``model.json``)
    and the model it was fine-tuned from (``init_meta``) never trained on, in store order."""
    n = int(store_attrs["n_pairs"])
    seen = trained_on(meta["training"], store_attrs, n)
    if init_meta is not None:
        seen |= trained_on(init_meta["training"], store_attrs, n)
    return np.nonzero(~seen)[0]


def iteration_scores(errors_t_m, errors_r_deg, dt_m: float, dr_deg: float) -> np.ndarray:
    """The score of each iteration count: ``(K,)`` medians over pairs of
    :math:`e_t / \\Delta t + e_R / \\Delta r` from ``(K, n)`` errors (metres, degrees)."""
    return np.median(np.asarray(errors_t_m) / dt_m + np.asarray(errors_r_deg) / dr_deg, axis=1)


def choose_iterations(scores) -> int:
    """``1 + argmin(scores)``: the first (fewest iterations) of the lowest scores."""
    return int(np.argmin(np.asarray(scores))) + 1


def checked_steps(r, key: str, prev, new, crops, depth_b_m, truncation_m: float) -> np.ndarray:
    """The tracker's depth check (:meth:`sixdof.trackers.render_compare.DeepTracker.checked_step`)
    on n pairs at once: per pair, of the candidates of the step from ``prev`` to ``new`` (n, 4, 4)
    (:func:`sixdof.trackers.render_compare.step_candidates`), the pose whose depth render in the
    pair's crop fits ``depth_b_m`` (n, S, S), metres, 0 missing) best; a tie goes to the smaller
    step."""
    from .trackers.render_compare import best_step, step_candidates

    cand = np.stack([step_candidates(a, b) for a, b in zip(prev, new)])  # (n, candidates, 4, 4)
    n, c = cand.shape[:2]
    _, dep, msk = r.render_tiles(key, cand.reshape(-1, 4, 4), [w for w in crops for _ in range(c)], rgb=False)
    dep, msk = dep.reshape(n, c, *dep.shape[1:]), msk.reshape(n, c, *msk.shape[1:])
    k = [best_step(depth_b_m[i], dep[i], msk[i], truncation_m) for i in range(n)]
    return cand[np.arange(n), k]


def run_closed_loop(model_dir, store, mesh_path, width_m: float, max_iterations: int = 3, n_pairs: int = 256,
                    device: str = "cpu", pose_samples: dict | None = None, depth_check: dict | None = None) -> dict:
    """The closed loop (module docstring) of the model in ``model_dir`` on held-out pairs of
    ``store`` (object mesh ``mesh_path``, width ``width_m``). ``pose_samples``
    (``{"count", "mm", "deg"}``, ``evaluate.pose_samples``): each iteration starts from the
    tracker's K poses about the estimate and takes the mean of their K results, as
    :class:`sixdof.trackers.render_compare.DeepTracker` does; None or a count of 1 is the single
    prediction. ``depth_check`` (``{"enabled", "truncation_mm"}``, ``evaluate.depth_check``): each
    iteration's step is checked as the tracker checks it (:func:`checked_steps`). Returns the curve: per ``k`` in ``0..max_iterations`` the median translation (mm)
    and rotation (degrees) errors and the score, and the chosen ``iterations``."""
    import torch

    from .networks import for_inference
    from .trackers.render_compare import pose_sample_offsets
    from .training import input_tensors, load_model

    net, meta = load_model(model_dir, device)
    net = for_inference(net)
    init = (meta["training"].get("init") or {}).get("model")
    init_meta = None
    if init:
        try:
            init_meta = read_json(Path(init) / "model.json")
        except (OSError, ValueError) as exc:
            raise ValueError(f"{model_dir}: the model it was fine-tuned from, {init}, is unreadable ({exc}); "
                             "its training pairs cannot be excluded") from None
    g = open_pairs(store)
    attrs = dict(g.attrs)
    spec = attrs["spec"]
    if (spec["crop_px"], spec["sampler"], spec["dt_m"], spec["dr_deg"]) != (meta["crop_px"], meta["sampler"], meta["dt_m"],
                                                                          meta["dr_deg"]):
        raise ValueError(f"{store}: its pairs (crop {spec['crop_px']} px, {spec['sampler']}, Dt {spec['dt_m']} m, "
                         f"Dr {spec['dr_deg']} deg) are not the ones {model_dir} is meant for")
    idx = held_out_indices(meta, attrs, init_meta)[: int(n_pairs)]
    if len(idx) == 0:
        raise ValueError(f"{store}: no pair that {model_dir} has not trained on")
    S, dt_m, dr_deg = int(meta["crop_px"]), float(meta["dt_m"]), float(meta["dr_deg"])
    T_a, T_b = stored_pair_poses(g, idx)
    rgb_b, dep_b = g["rgb_b"][idx], g["depth_b"][idx].astype(np.float32)
    crops = crop_windows(T_a, width_m, meta["margin"], SYNTH_CAMERA, S)
    r, key = pair_mesh_renderer(mesh_path, S)
    srgb = r.albedo_is_srgb(key)
    ps = pose_samples or {"count": 1, "mm": 0.0, "deg": 0.0}
    offsets = pose_sample_offsets(int(ps["count"]), mm_to_m(ps["mm"]), np.deg2rad(ps["deg"]))
    K, n = len(offsets), len(idx)
    # pair i's K starts are rows i*K .. i*K + K - 1, all in pair i's window and against its B
    crops_k = [c for c in crops for _ in range(K)]
    a_z, rgb_bk, dep_bk = np.repeat(T_a[:, 2, 3], K), np.repeat(rgb_b, K, 0), np.repeat(dep_b, K, 0)
    check_m = mm_to_m(depth_check["truncation_mm"]) if depth_check and depth_check.get("enabled") else None
    # B's depth in metres for the check: relative to pose A's depth, clipped at FAR_M (then unknown)
    dep_b_m = np.where(np.abs(dep_b) < FAR_M, dep_b + T_a[:, 2, 3, None, None], 0.0) if check_m else None
    est = T_a.copy()
    err_t, err_r = [translation_error_m(est, T_b)], [rotation_error_deg(est, T_b)]
    for _ in range(int(max_iterations)):
        starts = apply_pose_change(np.repeat(est, K, 0), np.tile(offsets[:, :3], (n, 1)), np.tile(offsets[:, 3:], (n, 1)))
        alb, dep, _ = r.render_tiles(key, starts, crops_k)
        z = starts[:, 2, 3]
        # B's depth is stored relative to pose A's depth (clipped, so not back to metres): shift it
        shift = (a_z - z)[:, None, None]
        d_b = np.where(dep_bk < FAR_M, np.clip(dep_bk + shift, -FAR_M, FAR_M), FAR_M).astype(np.float32)
        rgb_a, d_a = rendered_image(alb, dep, crops_k, z[:, None, None], srgb)
        xa, xb = input_tensors(rgb_a, d_a, rgb_bk, d_b, meta["mean"], meta["std"], device)
        with torch.inference_mode():
            y = net(xa, xb).cpu().numpy()
        d_t, rv = decode_labels(y, dt_m, np.deg2rad(dr_deg))
        moved = apply_pose_change(starts, d_t, rv).reshape(n, K, 4, 4)
        new = moved[:, 0] if K == 1 else np.stack([mean_pose(m) for m in moved])
        est = new if check_m is None else checked_steps(r, key, est, new, crops, dep_b_m, check_m)
        err_t.append(translation_error_m(est, T_b))
        err_r.append(rotation_error_deg(est, T_b))
    scores = iteration_scores(err_t, err_r, dt_m, dr_deg)
    return {"model": str(model_dir), "store": str(store), "object": attrs["object"], "pairs": int(len(idx)),
            "pose_samples": K, "depth_check_mm": None if check_m is None else float(m_to_mm(check_m)),
            "iterations": choose_iterations(scores[1:]),
            "curve": [{"k": k, "median_mm": float(np.median(m_to_mm(err_t[k]))), "median_deg": float(np.median(err_r[k])),
                       "score": float(scores[k])} for k in range(len(scores))]}


def run_closed_loop_job(model_dir, store, mesh_path, info_json, out_json, max_iterations: int, n_pairs: int,
                        log=None, pose_samples: dict | None = None, depth_check: dict | None = None) -> dict:
    """The ``closed_loop`` job: :func:`run_closed_loop` on one object, written atomically to ``out_json``."""
    import torch

    torch.set_num_threads(1)
    res = run_closed_loop(model_dir, store, mesh_path, read_json(info_json)["width_m"], max_iterations, n_pairs,
                          pose_samples=pose_samples, depth_check=depth_check)
    atomic.write_text(out_json, json.dumps(res, indent=2) + "\n")
    if log is not None:
        for c in res["curve"]:
            log.info("k=%d: %.2f mm, %.2f deg, score %.4f", c["k"], c["median_mm"], c["median_deg"], c["score"])
        log.info("%s on %s (%d held-out pairs): %d iterations", model_dir, store, res["pairs"], res["iterations"])
    return res


def read_iterations(path) -> int:
    """The chosen iteration count of a closed-loop file (:func:`run_closed_loop`)."""
    data = read_json(path)
    k = data.get("iterations") if isinstance(data, dict) else None
    if not isinstance(k, int) or isinstance(k, bool) or k < 1:
        raise ValueError(f"{path}: key 'iterations': a positive integer expected (found {k!r})")
    return k
