"""Feature pictures of one ego frame: for each late link, the stale feature, the compensator's
estimate and the true current feature (channel norms), the errors of the stale map and of the
estimate against the truth (moving cells outlined), and time modulation's confidence M."""

from __future__ import annotations

from typing import Any

import numpy as np

from latcoop.core.errors import DataError
from latcoop.model.predictions import Predictions

COLUMNS = (("stale", "stale feature |F(t - tau)|"), ("estimate", "estimate |F~(t)|"), ("true", "true |F(t)|"),
           ("stale_error", "stale error |F(t - tau) - F(t)|"), ("estimate_error", "estimate error |F~(t) - F(t)|"),
           ("confidence", "confidence M"))


def check_features(run: Predictions) -> None:
    """A one-line DataError unless the run's predictions hold a compensator's feature maps."""
    if "links" not in run.frames[0]:
        raise DataError(f"{run.path} holds no feature maps: its compensator ({run.method}) passes the received feature through. "
                        "Predict with a learnt compensator (e.g. a SyncNet checkpoint) to draw them.")


def feature_figure(run: Predictions, record: dict[str, Any]) -> Any:
    """The figure of ``record``'s late links (delivered, tau > 0), or None if it has none."""
    import matplotlib.pyplot as plt

    links = record["links"]
    tau = record["tau"][links["slot"]]
    rows = [i for i in range(len(tau)) if int(tau[i]) > 0]
    if not rows:
        return None
    columns = [(key, title) for key, title in COLUMNS if key in links]
    fig, axes = plt.subplots(len(rows), len(columns), figsize=(2.6 * len(columns), 2.6 * len(rows) + 0.8), squeeze=False)
    for r, i in enumerate(rows):
        features = [links[k][i].float().numpy() for k in ("stale", "estimate", "true")]
        errors = [links[k][i].float().numpy() for k in ("stale_error", "estimate_error")]
        top, worst = max(f.max() for f in features) or 1.0, max(e.max() for e in errors) or 1.0
        for c, (key, title) in enumerate(columns):
            ax = axes[r, c]
            value = links[key][i].float().numpy()
            scale = (0.0, 1.0) if key == "confidence" else (0.0, worst) if key.endswith("error") else (0.0, top)
            image = ax.imshow(value, origin="lower", cmap="magma" if key.endswith("error") else "viridis", vmin=scale[0], vmax=scale[1])
            if key.endswith("error") and "moving" in links:
                ax.contour(np.asarray(links["moving"][i].float().numpy()), levels=[0.5], colors="cyan", linewidths=0.7)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(title, fontsize=8)
            if c == 0:
                ax.set_ylabel(f"neighbour slot {int(links['slot'][i])}, tau={int(tau[i])}", fontsize=8)
            fig.colorbar(image, ax=ax, fraction=0.046, pad=0.02)
    fig.suptitle(f"{run.method}, sample {record['index']} (scene {record.get('scene')}, t={record.get('t')}): "
                 "channel norms on the collaboration layer's cells; cyan: cells of moving cars", fontsize=9)
    fig.tight_layout()
    return fig
