"""Event taps against W_max taps on a real run (slow): the same catalog for every event the
event taps cover; the others are flagged ``truncated``.

The taps do not act on the model, so the two runs of the small study on one specimen (the
session's reference run, ``output.ae_taps = "event"``, and the same study with
``"window_max"``) break the same bonds at the same steps and write the same body sums; the
analysis clusters the same events.  Where the event taps end, an event whose window needs
more is cut (``truncated`` = 2), so it may differ; every other event must be equal bit for bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mcsflow.ae import analyse_run
from mcsflow.io import open_group
from tests.run.conftest import POST_PEAK, Reference, _reference


@pytest.mark.slow
def test_event_taps_give_the_window_max_catalog(
    reference_run: Reference, specimen_store: Path, tmp_path: Path
) -> None:
    sections = {**POST_PEAK, "output": {"ae_taps": "window_max"}}
    full = _reference(tmp_path, specimen_store, "window_max", sections)
    taps_e = open_group(reference_run.store, "ae_taps")
    taps_w = open_group(full.store, "ae_taps")
    assert taps_e.attrs["tap_rule"] == "event" and taps_w.attrs["tap_rule"] == "window_max"
    assert json.loads(taps_e.attrs["tap_ae"])["cluster"] == "contact"
    ce = open_group(reference_run.store, "cracks").load()
    cw = open_group(full.store, "cracks").load()
    assert np.array_equal(ce.step.values, cw.step.values)
    assert np.array_equal(ce.bond.values, cw.bond.values)
    rows_e = open_group(reference_run.store, "ae_body_taps").sizes["body_tap"]
    rows_w = open_group(full.store, "ae_body_taps").sizes["body_tap"]
    assert rows_e < rows_w
    ev_e = analyse_run(reference_run.store, workers=0, write=False)
    ev_w = analyse_run(full.store, workers=0, write=False)
    assert ev_e.sizes["event"] == ev_w.sizes["event"] > 10
    for k in ("start_step", "nominal_end_step", "member_crack", "n_cracks"):
        assert np.array_equal(ev_e[k].values, ev_w[k].values), k
    te, tw = ev_e.truncated.values, ev_w.truncated.values
    assert np.all(te[tw > 0] > 0)  # cut with W_max taps: cut with event taps too
    ok = te == 0
    for k in ("m0", "mw", "peak_step", "end_step", "mxx", "mxy", "myx", "myy", "source_type"):
        a, b = ev_e[k].values[ok], ev_w[k].values[ok]
        assert np.array_equal(a, b, equal_nan=np.issubdtype(a.dtype, np.floating)), k
    n_cut = int(np.sum(te != tw))
    print(
        f"events {te.size}: truncated with event taps {int(np.sum(te > 0))} "
        f"(W_max taps {int(np.sum(tw > 0))}, cut by the event taps {n_cut}); "
        f"body-tap rows {rows_e} vs {rows_w}"
    )
    assert n_cut <= max(2, 0.05 * te.size)
