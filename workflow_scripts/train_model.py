import shutil

import torch

from sixdof.runlog import log_to
from sixdof.training import train_model

with log_to(snakemake.log[0]) as log:
    p, t = snakemake.params, snakemake.params.train
    torch.set_num_threads(snakemake.threads)
    summary = train_model(list(snakemake.input.stores), snakemake.output.model, p.plan["network"], epochs=t["epochs"],
                          batch_size=t["batch_size"], lr=p.plan["lr"], weight_decay=t["weight_decay"],
                          val_fraction=t["val_fraction"], seed=p.seed, max_pairs_per_epoch=p.plan["max_pairs_per_epoch"],
                          checkpoint_dir=p.checkpoint_dir, device=t["device"], curve_png=snakemake.output.curve, log=log,
                          lr_schedule=t["lr_schedule"], init_model=snakemake.input.init[0] if snakemake.input.init else None,
                          occluder=p.plan.get("occluder"), hands=p.plan.get("hands"))
    shutil.rmtree(p.checkpoint_dir, ignore_errors=True)  # the model is saved: nothing left to resume
    log.info("best epoch %d, validation loss %.4f, %d train / %d validation pairs on %s", summary["best_epoch"],
             summary["best_val_loss"], summary["n_train"], summary["n_val"], summary["device"])
    log.info("validation correlation per output: %s",
             ", ".join(f"{k} {v:.3f}" for k, v in summary["val_correlation"].items()))
