"""The study-3 stage on a tiny P3-only config: the grid, a full run, the export via the service."""

import re
import socket
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from workflow_helpers import snakemake

from synergy_elbow.config import validate_config

pytestmark = pytest.mark.workflow

TINY = {
    "data": {
        "protocols": ["P3"],
        "synthetic": {
            "subjects": {"P1": 1, "P2": 1, "P3": 2},
            "amputees": {"P1": 0, "P2": 0, "P3": 1},
            "p3_repetitions": 2,
        },
    },
    "study3": {
        "network": {"conv_channels": 8, "lstm_hidden": 16},
        "training": {"epochs": 4, "min_epochs": 1, "patience": 2},
    },
}
STUDY3_JOBS = {
    "train_pmodels_study3": 2,
    "generic_data_study3": 1,
    "train_generic_study3": 2,
    "evaluate_study3": 1,
    "amputee_study3": 1,
    "export_study3": 1,
    "summarise_study3": 1,
}


def planned(workdir: Path) -> dict[str, int]:
    out = snakemake(workdir, "-n")
    text = out.stdout + out.stderr
    table = text[text.index("Job stats:") :].split("total")[0]
    return {k: int(v) for k, v in re.findall(r"^(\w+)\s+(\d+)$", table, flags=re.M)}


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> Path:
    wd = tmp_path_factory.mktemp("tiny3")
    (wd / "config.yaml").write_text(yaml.safe_dump(validate_config(TINY)))
    jobs = planned(wd)
    assert {k: jobs.get(k) for k in STUDY3_JOBS} == STUDY3_JOBS
    assert not any(k.endswith("study1") or k.endswith("study2") for k in jobs)
    snakemake(wd, "--cores", "2")
    return wd


def test_no_study3_jobs_without_p3(tmp_path):
    cfg = {"data": {"protocols": ["P2"], "synthetic": {"subjects": {"P2": 1}}}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(validate_config(cfg)))
    assert not any(k.endswith("study3") for k in planned(tmp_path))


def test_tables_and_summary_are_sane(ran):
    study = ran / "results/study3"
    metrics = pd.read_parquet(study / "evaluation/metrics.parquet")
    assert set(metrics["model"]) == {"p", "g", "gavg"}
    assert set(metrics["test_subject"]) == {"S01", "S02"}
    rmse = metrics[metrics["metric"] == "rmse_deg"]["value"]
    assert np.isfinite(rmse).all() and (rmse > 0).all() and (rmse < 90).all()
    table = pd.read_csv(study / "tables/table_4_1.csv")
    assert table["subject"].tolist() == ["S01", "S02", "mean"]
    training = pd.read_csv(study / "tables/training.csv").set_index(["model", "inputs"])
    assert training.loc[("gavg", "6dof"), "n_windows"] < training.loc[("g", "6dof"), "n_windows"]
    touch = pd.read_csv(study / "tables/touch.csv")
    measured = touch[touch["model"] == "measured"]
    assert (measured["touched"] == measured["movements"]).all()  # the subjects did touch
    assert "A01" in set(touch["subject"])
    summary = (study / "summary.md").read_text()
    assert "synthetic" in summary and "23.24 %" in summary and "amputee" in summary
    figures = ("evaluation/traces.png", "evaluation/fingertip.png", "amputee/A01/fingertip.png")
    for figure in figures:
        assert (study / figure).stat().st_size > 10_000


def test_exported_model_serves_the_amputee(ran):
    from synergy_elbow.realtime.export import load_realtime
    from synergy_elbow.realtime.protocol import parse_output
    from synergy_elbow.realtime.replay import replay
    from synergy_elbow.realtime.service import Service, ServiceConfig

    study = ran / "results/study3/export"
    assert (pd.read_parquet(study / "check.parquet")["max_abs_diff_deg"] < 1e-4).all()
    module, meta = load_realtime(study / "g_6dof.ts")
    movements = pd.read_parquet(ran / "results/preprocess/P3/A01/s1.movements.parquet")
    frames = movements[movements["movement"] == 0][meta["columns"]].to_numpy(float)
    window = torch.from_numpy(np.repeat(frames[:1], meta["window"], axis=0)[None])
    assert module(window).shape == (1, 2)
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(5.0)
    cfg = ServiceConfig(
        model=study / "g_6dof.ts", listen=("127.0.0.1", 0), send_to=sink.getsockname()
    )
    service = Service(cfg)
    ready = threading.Event()
    thread = threading.Thread(target=service.run, kwargs={"ready": ready.set})
    thread.start()
    try:
        assert ready.wait(10)
        stats = replay(frames, service.address, rate_hz=120.0)
        received = [parse_output(sink.recv(256)) for _ in range(stats.frames)]
    finally:
        service.stop.set()
        thread.join(5)
        sink.close()
    assert [r.seq for r in received] == list(range(len(frames)))
    assert all(r.status == "ok" and np.isfinite(r.values).all() for r in received)
