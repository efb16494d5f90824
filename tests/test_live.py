"""The live path as a controller's input: causal filter, the offline replay of the service,
bad frames that must never reach a motor, the ensemble spread, and a loopback fuzz."""

import math
import queue
import socket
import threading
import time

import numpy as np
import pandas as pd
import pytest
from realtime_helpers import udp_service
from scipy import signal

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.preprocess import butterworth_lowpass
from synergy_elbow.realtime.export import (
    export_ensemble,
    export_torchscript,
    load_realtime,
    save_realtime_source,
)
from synergy_elbow.realtime.live import CausalLowpass, LiveRules, group_delay_ms, live_config
from synergy_elbow.realtime.predictor import FrameHandler, Predictor
from synergy_elbow.realtime.protocol import (
    Frame,
    FrameError,
    format_frame,
    parse_frame,
    parse_output,
)
from synergy_elbow.realtime.service import LatencyHistogram
from synergy_elbow.realtime.simulate import stream_recording
from synergy_elbow.train import realtime_extra

COLUMNS = ["sh_x", "sh_y", "sh_z"]
DOFS = ["sh_x", "sh_y", "sh_z", "el_x", "el_y"]
SPEC = ModelSpec(
    kind="cnn_lstm", n_inputs=3, n_outputs=2, conv_channels=8, kernel_size=3, lstm_hidden=16
)


def _source(path, seed: int) -> None:
    scaling = pd.DataFrame(
        {
            "column": DOFS,
            "center_deg": [5.0, 40.0, 20.0, 0.0, 60.0],
            "half_range_deg": [30.0, 60.0, 40.0, 45.0, 70.0],
        }
    )
    W, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(5, 2)))
    extra = realtime_extra(COLUMNS, scaling, synergy_dofs=DOFS, synergy_W=W)
    save_realtime_source(path, build_model(SPEC, seed=seed), SPEC, extra)


@pytest.fixture(scope="module")
def models(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("live")
    for seed in range(3):
        _source(tmp / f"m{seed}.pt", seed)
    export_torchscript(tmp / "m0.pt", tmp / "single.ts")
    export_ensemble([tmp / f"m{s}.pt" for s in range(3)], tmp / "ensemble.ts")
    return {"dir": tmp, "single": tmp / "single.ts", "ensemble": tmp / "ensemble.ts"}


def _reach(n: int = 600, seed: int = 0) -> np.ndarray:
    """A rest, a reach and a return, with 20 Hz noise on top (deg)."""
    t = np.arange(n) / 120.0
    s = np.clip((t - 1.0) / 2.0, 0, 1)
    smooth = 10 * s**3 - 15 * s**4 + 6 * s**5
    base = np.array([5.0, 30.0, 20.0]) + np.outer(smooth, [15.0, 50.0, 25.0])
    noise = np.random.default_rng(seed).normal(0, 1.0, (n, 3))
    return base + noise + 5.0 * np.sin(2 * np.pi * 20 * t)[:, None]


def _handler(path, **live) -> FrameHandler:
    module, meta = load_realtime(path)
    cfg = live_config(meta, **live)
    predictor = Predictor(module, n_inputs=3, window=10, members=int(meta["members"]))
    return FrameHandler(predictor, cfg)


def _feed(handler: FrameHandler, datagrams):
    out = []
    for data in datagrams:
        try:
            out.append(handler.frame(parse_frame(data, 3)))
        except FrameError as err:
            out.append(handler.error(err))
    return out


# --- the causal filter -------------------------------------------------------------------------


def test_causal_lowpass_equals_scipy_sosfilt_from_the_steady_state():
    x = _reach(400)
    lp = CausalLowpass(cutoff_hz=10.0, order=6, fs_hz=120.0, n_channels=3)
    ours = lp.run(x)
    zi = signal.sosfilt_zi(lp.sos)[:, :, None] * x[0][None, None, :]
    ref = signal.sosfilt(lp.sos, x, axis=0, zi=zi)[0]
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    block = butterworth_lowpass(x, cutoff_hz=10.0, order=6, fs_hz=120.0, zero_phase=False)
    np.testing.assert_allclose(ours, block, atol=1e-9)


def test_causal_lowpass_starts_at_rest_without_transient():
    lp = CausalLowpass(cutoff_hz=10.0, order=6, fs_hz=120.0, n_channels=3)
    rest = np.array([12.0, -40.0, 95.0])
    out = lp.run(np.tile(rest, (240, 1)))
    np.testing.assert_allclose(out, np.tile(rest, (240, 1)), atol=1e-9)


def test_causal_lowpass_gain_at_cutoff_and_delay():
    fs, n = 120.0, 4800
    t = np.arange(n) / fs
    lp = CausalLowpass(cutoff_hz=10.0, order=6, fs_hz=fs, n_channels=1)
    for f, expected in ((10.0, 1 / np.sqrt(2)), (1.0, 1.0), (30.0, 0.0)):
        lp.reset()
        y = lp.run(np.sin(2 * np.pi * f * t)[:, None])[n // 2 :, 0]
        assert np.sqrt(2) * y.std() == pytest.approx(expected, abs=0.01)
    # a 1 Hz sine comes out shifted by the group delay (tens of ms), unchanged in amplitude
    delay = group_delay_ms(cutoff_hz=10.0, order=6, fs_hz=fs, at_hz=1.0)
    assert 30 < delay < 100
    lp.reset()
    y = lp.run(np.sin(2 * np.pi * 1.0 * t)[:, None])[:, 0]
    shifted = np.sin(2 * np.pi * 1.0 * (t - delay / 1e3))
    assert np.abs(y[n // 2 :] - shifted[n // 2 :]).max() < 0.01


def test_filter_removes_high_frequency_noise_from_the_prediction(models):
    clean = _reach(600)
    noisy = clean + 5.0 * np.sin(2 * np.pi * 20 * np.arange(600) / 120.0)[:, None]
    module, meta = load_realtime(models["single"])
    moved = {}
    for on in (True, False):
        cfg = live_config(meta, filter=on)
        a = stream_recording(module, meta, clean, cfg=cfg)[["el_x", "el_y"]].to_numpy()
        b = stream_recording(module, meta, noisy, cfg=cfg)[["el_x", "el_y"]].to_numpy()
        moved[on] = float(np.sqrt(np.mean((a - b) ** 2)))
    assert moved[True] < 0.1 * moved[False]


# --- the offline replay is the service ---------------------------------------------------------


@pytest.mark.parametrize("which", ["single", "ensemble"])
def test_service_answers_equal_the_offline_stream(models, which):
    from realtime_helpers import replay_through

    frames = _reach(360)
    frames[100, 1] = np.nan  # a bad frame: held
    module, meta = load_realtime(models[which])
    offline = stream_recording(module, meta, frames, cfg=live_config(meta))
    received = replay_through(models[which], frames)
    assert [r.seq for r in received] == offline["frame"][offline["sent"] != ""].tolist()
    sent = offline[offline["sent"] != ""]
    assert [r.status for r in received] == sent["sent"].tolist()
    np.testing.assert_allclose([r.values for r in received], sent[["el_x", "el_y"]], atol=1e-4)
    np.testing.assert_allclose(
        [r.spread for r in received], sent[["sd_el_x", "sd_el_y"]], atol=1e-4
    )
    if which == "ensemble":
        assert (sent["sd_el_x"] > 0).all()


def test_offline_stream_matches_the_per_frame_handler(models):
    frames = _reach(200)
    frames[50:53] = np.nan
    module, meta = load_realtime(models["ensemble"])
    table = stream_recording(module, meta, frames, cfg=live_config(meta))
    handler = _handler(models["ensemble"])
    decisions = _feed(handler, [format_frame(i, i / 120, r) for i, r in enumerate(frames)])
    assert table["status"].tolist() == [d.status for d in decisions]
    got = np.array([d.output for d in decisions if d.output is not None])
    np.testing.assert_allclose(got, table.dropna(subset=["el_x"])[["el_x", "el_y"]], atol=1e-5)


# --- never lie to the controller ---------------------------------------------------------------


def test_huge_value_is_out_of_range_and_never_reaches_the_output(models):
    h = _handler(models["single"])
    first = _feed(h, [b"0 0.0 1 0.01 1e308"])[0]
    assert (first.status, first.output) == ("out_of_range", None)  # nothing to hold yet
    ok = _feed(h, [b"1 0.01 1 2 3"])[0]
    after = _feed(h, [b"2 0.02 1 0.01 1e308", b"3 0.03 -400 2 3"])
    assert [d.status for d in after] == ["out_of_range", "out_of_range"]
    assert all(d.sent == "held" and np.array_equal(d.output, ok.output) for d in after)
    nxt = _feed(h, [f"{i} 0.0 1 2 3".encode() for i in range(4, 20)])
    assert all(d.sent == "ok" and np.isfinite(d.output).all() for d in nxt)


def test_outputs_are_clamped_to_the_range_of_motion(models):
    h = _handler(models["single"], rom_deg={"el_x": (-1.0, 1.0), "el_y": (70.0, 71.0)})
    for d in _feed(h, [format_frame(i, 0.0, r) for i, r in enumerate(_reach(60))]):
        assert -1.0 <= d.output[0] <= 1.0 and 70.0 <= d.output[1] <= 71.0
        assert d.clamped


def test_non_finite_model_output_is_held_not_sent(models):
    h = _handler(models["single"])
    good = _feed(h, [b"0 0.0 1 2 3"])[0]
    h.predictor.module = lambda x: x[:, -1, :2] * float("nan")
    bad = _feed(h, [b"1 0.0 1 2 3"])[0]
    assert (bad.status, bad.sent) == ("bad_output", "held")
    np.testing.assert_array_equal(bad.output, good.output)


def test_a_stray_sequence_number_is_ignored(models):
    h = _handler(models["single"])
    rows = _reach(60)
    before = _feed(h, [format_frame(i, 0.0, rows[i]) for i in range(20)])
    stray = _feed(h, [format_frame(10**12, 0.0, rows[20])])[0]
    assert (stray.status, stray.output) == ("seq_jump", None)
    after = _feed(h, [format_frame(i, 0.0, rows[i]) for i in range(20, 60)])
    assert [d.status for d in after] == ["ok"] * 40
    assert all(d.sent == "ok" for d in before + after)


def _stream(rows: np.ndarray, start: int = 0, t0: float = 0.0) -> list[Frame]:
    return [Frame(start + i, t0 + i / 120, tuple(r)) for i, r in enumerate(rows)]


def _decide(handler: FrameHandler, frames: list[Frame], now0: float = 0.0) -> list:
    """Each frame received ``1/120 s`` after the one before, from ``now0``."""
    return [handler.frame(f, now=now0 + i / 120) for i, f in enumerate(frames)]


def test_a_sender_that_restarts_its_numbering_is_followed(models):
    h = _handler(models["single"])
    rows = _reach(40)
    _decide(h, _stream(rows[:20], start=1000))
    restart = _decide(h, _stream(rows[5:20], start=5, t0=0.5), now0=0.5)  # its clock goes on
    assert [d.status for d in restart[:3]] == ["out_of_order", "out_of_order", "resync"]
    assert [d.status for d in restart[3:]] == ["ok"] * 12
    fresh = _handler(models["single"])
    again = _decide(fresh, _stream(rows[7:20], start=7))
    np.testing.assert_array_equal(restart[2].output, again[0].output)  # window, filter reset


def test_stale_frames_never_restart_the_stream_nor_drop_live_ones(models):
    """Bursts of old frames (1,000 and 50 behind, their own older ``t``), however many in a
    row, are ``out_of_order``, never answered; the live frames after them are answered as if
    the stale ones had never come."""
    rows = _reach(1300)
    live = _stream(rows)
    h, clean = _handler(models["single"]), _handler(models["single"])
    expected = _decide(clean, live)
    got = _decide(h, live[:1200])
    for behind in (1000, 50):
        stale = live[1200 - behind : 1200 - behind + 6]
        for d in [h.frame(f, now=1200 / 120) for f in stale]:
            assert (d.status, d.output) == ("out_of_order", None)
    got += _decide(h, live[1200:], now0=1200 / 120)
    assert [d.status for d in got] == [d.status for d in expected]
    np.testing.assert_array_equal([d.output for d in got], [d.output for d in expected])


def test_a_lone_seq_zero_or_stray_is_ignored(models):
    h = _handler(models["single"])
    rows = _reach(60)
    _decide(h, _stream(rows[:30]))
    for seq, t in ((0, 0.0), (0, 99.0), (10**12, 0.3)):
        d = h.frame(Frame(seq, t, (1.0, 127.0, 3.0)), now=0.25)
        assert d.output is None and d.status in ("out_of_order", "seq_jump")
    after = _decide(h, _stream(rows[30:], start=30, t0=0.25), now0=0.25)
    assert [d.status for d in after] == ["ok"] * 30


def test_a_sender_whose_clock_restarts_is_followed_once_its_old_numbering_stops(models):
    """``seq`` and ``t`` both start again (a replay tool restarted): while the old numbering
    is live nothing of the new one is answered; once it has taken no frame for ``max_jump /
    fs_hz`` (1 s), three consecutive frames restart the stream."""
    h = _handler(models["single"])
    rows = _reach(400)
    _decide(h, _stream(rows[:200], start=5000, t0=40.0), now0=40.0)
    last = 40.0 + 199 / 120
    new = _decide(h, _stream(rows[200:], start=0), now0=last + 1 / 120)
    first = next(i for i, d in enumerate(new) if d.status == "resync")
    assert all(d.output is None for d in new[:first])
    assert first + 1 == 120  # new[i] arrives (i + 1) / 120 s after the old stream's last
    assert [d.status for d in new[first + 1 :]] == ["ok"] * (len(new) - first - 1)


def test_a_non_finite_state_recovers_on_the_next_valid_frame(models):
    """The issue's case: a huge (but finite) bound lets three frames of 1e300 in; the
    filter's state overflows and they are held (``bad_output``); the window and the filter
    are re-initialised from the next valid frame, so every valid frame after them is
    answered exactly as a fresh stream starting there."""
    h = _handler(models["single"], input_bound_deg=1e308)
    rows = _reach(70)
    rows[20:23] = 1e300
    ds = _decide(h, _stream(rows))
    assert [d.status for d in ds[20:23]] == ["bad_output"] * 3
    assert all(d.sent == "held" and np.array_equal(d.output, ds[19].output) for d in ds[20:23])
    fresh = _decide(_handler(models["single"], input_bound_deg=1e308), _stream(rows[23:], 23))
    assert [d.sent for d in ds[23:]] == ["ok"] * 47
    np.testing.assert_array_equal([d.output for d in ds[23:]], [d.output for d in fresh])


def test_a_bad_output_re_initialises_the_window_and_filter(models):
    h = _handler(models["single"])
    rows = _reach(40)
    good = _decide(h, _stream(rows[:10]))
    module = h.predictor.module
    h.predictor.module = lambda x: x[:, -1, :2] * float("nan")
    bad = h.frame(Frame(10, 10 / 120, tuple(rows[10])), now=10 / 120)
    h.predictor.module = module
    assert (bad.status, bad.sent) == ("bad_output", "held")
    np.testing.assert_array_equal(bad.output, good[-1].output)
    nxt = _decide(h, _stream(rows[11:], 11, 11 / 120), now0=11 / 120)
    fresh = _decide(_handler(models["single"]), _stream(rows[11:], 11))
    np.testing.assert_array_equal([d.output for d in nxt], [d.output for d in fresh])
    assert "re-initialised" in nxt[0].note


def test_the_input_bound_must_be_finite():
    for bound in (math.inf, math.nan, 0.0):
        with pytest.raises(ValueError, match="input_bound_deg"):
            LiveRules(input_bound_deg=bound)


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"\xd9\xa1 0.0 1 2 3", "malformed"),  # Arabic-Indic digit one
        ("1 0.0 \u0661 2 3".encode(), "malformed"),
        (b"1 0.0 1_0 2 3", "not_finite"),
        (b"9" * 4000 + b" 0.0 1 2 3", "malformed"),
        (b"1 0.0 " + b"1" * 40 + b" 2 3", "malformed"),
        (b"1 0.0 1 2 3 " + b" " * 600, "malformed"),
        (b"1 nan 1 2 3", "malformed"),
        (b"1 0.0 1 2 1e999", "not_finite"),
    ],
)
def test_bad_fields_are_rejected(data, reason):
    with pytest.raises(FrameError) as err:
        parse_frame(data, 3)
    assert err.value.reason == reason


def test_malformed_frames_are_never_answered(models):
    h = _handler(models["single"])
    _feed(h, [b"0 0.0 1 2 3"])
    for d in _feed(h, [b"1 nan 1 2 3", b"junk", "2 0.0 \u0661 2 3".encode()]):
        assert (d.status, d.output) == ("malformed", None)


def test_nothing_is_sent_before_the_first_valid_prediction(models):
    h = _handler(models["single"])
    ds = _feed(h, [b"0 0.0 1 nan 3", b"1 0.0 1 2", b"2 0.0 999 2 3", b"3 0.0 1 2 3"])
    assert [d.output is None for d in ds] == [True, True, True, False]


def test_unsure_above_the_spread_threshold(models):
    module, meta = load_realtime(models["ensemble"])
    frames = _reach(120)
    sure = stream_recording(module, meta, frames, cfg=live_config(meta))
    threshold = float(np.median(sure[["sd_el_x", "sd_el_y"]].max(axis=1)))
    table = stream_recording(module, meta, frames, cfg=live_config(meta, unsure_sd_deg=threshold))
    assert set(sure["sent"]) == {"ok"} and set(table["sent"]) == {"ok", "unsure"}
    np.testing.assert_array_equal(table["el_x"], sure["el_x"])  # the angles are still sent


def test_latency_histogram_is_bounded_and_accurate():
    rng = np.random.default_rng(0)
    values = rng.lognormal(np.log(1e-3), 0.6, 200_000)
    hist = LatencyHistogram()
    for v in values:
        hist.add(float(v))
    assert hist.counts.size < 2000
    for q in (0.5, 0.99, 0.999):
        assert hist.quantile(q) == pytest.approx(np.quantile(values, q), rel=0.011)


def test_config_and_cli_switch_the_filter_off(models):
    from synergy_elbow.realtime.__main__ import _live_overrides, parser

    _, meta = load_realtime(models["single"])
    assert live_config(meta).filter is True
    args = parser().parse_args(["serve", "--model", "m.ts", "--no-filter", "--rom-el-y", "5,90"])
    cfg = live_config(meta, **_live_overrides(args))
    assert cfg.filter is False and cfg.rom_deg["el_y"] == (5.0, 90.0)
    assert cfg.rom_deg["el_x"] == LiveRules().rom_deg["el_x"]


# --- loopback: kernel drops and the fuzz -------------------------------------------------------


def _collect(sink: socket.socket, *, quiet_s: float = 0.3) -> list:
    sink.settimeout(quiet_s)
    out = []
    while True:
        try:
            out.append(parse_output(sink.recv(512)))
        except TimeoutError:
            return out


def _stall_first(monkeypatch, release: threading.Event) -> None:
    """The service's first datagram blocks it until ``release`` (the receive buffer fills)."""
    from synergy_elbow.realtime.service import Service

    handle = Service.handle

    def stalled(self, *args):
        if self.stats.datagrams == 0:
            release.wait(10)
        handle(self, *args)

    monkeypatch.setattr(Service, "handle", stalled)


@pytest.mark.parametrize("stop", [False, True], ids=["served", "stopped"])
def test_every_datagram_is_accounted_for(models, monkeypatch, stop):
    """20,000 datagrams flooded into a stalled service: the kernel drops what the receive
    buffer cannot hold; served, the service then reads the rest; stopped while stalled (as
    SIGTERM's handler does), it drains and counts the queued ones. Either way datagrams
    seen, drained and dropped by the kernel add up to those sent, in the summary too."""
    release = threading.Event()
    _stall_first(monkeypatch, release)
    n = 20_000
    with udp_service(models["single"]) as (service, sink):
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for i in range(n):
            sender.sendto(format_frame(i, i / 120, (1.0, 2.0, 3.0)), service.address)
        if stop:
            service.stop.set()
        release.set()
        if not stop:
            _drained(service)
        sender.close()
    summary = service.stats.summary()
    assert summary["kernel_drops"] > 0 and (summary["drained"] > 0) == stop
    assert summary["datagrams"] + summary["drained"] + summary["kernel_drops"] == n


def _fuzz(rng: np.random.Generator, n: int) -> list[bytes]:
    """Random bytes, extreme numbers, huge/negative/old sequence numbers, non-UTF-8,
    Unicode digits and oversized datagrams."""
    makers = [
        lambda: rng.bytes(int(rng.integers(0, 80))),
        lambda: f"{rng.integers(0, 10**6)} 0.0 {rng.choice(['1e308', '-1e308', '1e-320'])} 2 3",
        lambda: f"{rng.integers(10**9, 10**17)} 0.0 1 2 3",
        lambda: f"-{rng.integers(1, 100)} 0.0 1 2 3",
        lambda: f"{rng.integers(0, 5)} 0.0 1 2 3",
        lambda: "\u0661\u0662 0.0 1 2 3",
        lambda: "1 0.0 " + " ".join(["1.5"] * int(rng.integers(4, 400))),
        lambda: f"{rng.integers(0, 10**4)} {rng.normal()} {rng.normal(0, 1e4)} 2 3",
        lambda: "9" * int(rng.integers(19, 4000)) + " 0.0 1 2 3",
        lambda: b"\xff\xfe\xfa" * int(rng.integers(1, 10)),
    ]
    out = []
    for _ in range(n):
        item = makers[int(rng.integers(len(makers)))]()
        out.append(item if isinstance(item, bytes) else item.encode())
    return out


def _send_paced(sock: socket.socket, to, datagrams) -> None:
    for data in datagrams:
        sock.sendto(data, to)
        time.sleep(0.0005)


def _offline(model, frames, **live) -> list:
    """The answers ``(seq, status, values)`` a fresh handler sends for ``frames``."""
    handler = _handler(model, **live)
    out = []
    for i, r in enumerate(frames):
        d = handler.frame(Frame(i, i / 120, tuple(float(v) for v in r)))
        if d.output is not None:
            out.append((i, d.sent, tuple(round(float(v), 6) for v in d.output)))
    return out


def _drained(service, quiet_s: float = 0.3) -> None:
    """Wait until the service has read every queued datagram (its count stops moving)."""
    seen = -1
    while seen != service.stats.datagrams:
        seen = service.stats.datagrams
        time.sleep(quiet_s)


def _flood(sock: socket.socket, service, datagrams) -> None:
    """Send in bursts of 500 (50 ms apart, so that most are read), then wait until read."""
    for k in range(0, len(datagrams), 500):
        for data in datagrams[k : k + 500]:
            sock.sendto(data, service.address)
        time.sleep(0.05)
    _drained(service)


def _answers(received) -> list:
    return [(o.seq, o.status, o.values) for o in received]


class _Sink:
    """Reads the service's answers while the test sends (a socket's default buffer holds
    only about 250); ``take()`` returns those received since the last call, once quiet."""

    def __init__(self, sink: socket.socket) -> None:
        self.sink, self.got, self.stop = sink, queue.SimpleQueue(), threading.Event()
        sink.settimeout(0.05)
        self.thread = threading.Thread(target=self._read)
        self.thread.start()

    def _read(self) -> None:
        while not self.stop.is_set():
            try:
                self.got.put(parse_output(self.sink.recv(512)))
            except TimeoutError:
                continue

    def take(self, quiet_s: float = 0.3) -> list:
        out = []
        while True:
            try:
                out.append(self.got.get(timeout=quiet_s))
            except queue.Empty:
                return out

    def close(self) -> None:
        self.stop.set()
        self.thread.join()


def test_loopback_fuzz_of_a_stranger_leaves_the_stream_unchanged(models):
    """A second sender's 20,000 fuzz datagrams, valid frames with ``seq 0`` among them, are
    ``foreign``: never decided, never answered; the stream is answered as if alone."""
    frames = _reach(240)
    valid = [format_frame(i, i / 120, r) for i, r in enumerate(frames)]
    fuzz = _fuzz(np.random.default_rng(7), 20_000)
    fuzz[::100] = [format_frame(0, 0.0, (1.0, 127.0, 3.0))] * len(fuzz[::100])
    with udp_service(models["single"]) as (service, sink):
        user = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        reader = _Sink(sink)
        _send_paced(user, service.address, valid[:120])
        answers = reader.take()
        _flood(stranger, service, fuzz)
        assert reader.take() == []
        _send_paced(user, service.address, valid[120:])
        answers += reader.take()
        reader.close(), user.close(), stranger.close()
    stats = service.stats
    assert stats.datagrams + stats.drained + stats.kernel_drops == len(fuzz) + len(valid)
    assert stats.statuses["foreign"] == stats.datagrams - len(valid) >= 2_000
    assert _answers(answers) == _offline(models["single"], frames)


def test_a_named_sender_is_the_only_one_served(models, tmp_path):
    """``--sender``: frames from any other address, even valid ones sent first, are logged as
    ``foreign`` and never answered; port 0 names every port of one host."""
    frames = [format_frame(i, i / 120, r) for i, r in enumerate(_reach(30))]
    named = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    named.bind(("127.0.0.1", 0))
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    log = tmp_path / "frames.csv"
    with udp_service(models["single"], log=log, sender=named.getsockname()) as (service, sink):
        reader = _Sink(sink)
        _send_paced(other, service.address, frames)
        assert reader.take() == []
        _send_paced(named, service.address, frames)
        answers = reader.take()
        reader.close()
    assert [o.seq for o in answers] == list(range(30))
    assert pd.read_csv(log)["status"].value_counts().to_dict() == {"foreign": 30, "ok": 30}
    with udp_service(models["single"], sender=("localhost", 0)) as (service, sink):
        reader = _Sink(sink)
        _send_paced(other, service.address, frames)
        assert len(reader.take()) == 30
        reader.close()
    named.close(), other.close()


def test_loopback_fuzz_of_the_stream_rules(models):
    """The stream's own sender misbehaving: bursts of stale frames (50 and 1,000 behind,
    with their old ``t``), three frames of 1e300 under a huge but finite bound, then 20,000
    fuzz datagrams and a restart of its numbering. The live frames are answered exactly as
    a fresh handler answers them alone (the 1e300 frames held, then recovered); no answer
    is ever non-finite or outside the range of motion; after the fuzz and a second of
    silence, a new numbering is followed from its third frame."""
    frames = _reach(1300)
    frames[1100:1103] = 1e300
    live = [format_frame(i, i / 120, r) for i, r in enumerate(frames)]
    rng = np.random.default_rng(11)
    sent = []
    for i, data in enumerate(live):
        sent.append(data)
        if i >= 1000 and i % 37 == 0:
            behind = int(rng.choice([50, 1000]))
            sent += live[i - behind : i - behind + int(rng.integers(3, 7))]
    fuzz = _fuzz(np.random.default_rng(8), 20_000)
    restart = [format_frame(i, i / 120, r) for i, r in enumerate(_reach(120, seed=1))]
    bound = {"input_bound_deg": 1e308}
    with udp_service(models["single"], live=bound) as (service, sink):
        user = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        reader = _Sink(sink)
        _send_paced(user, service.address, sent)
        answers = reader.take()
        _flood(user, service, fuzz)
        during = reader.take()
        time.sleep(1.1)  # the fuzz's numbering stops
        _send_paced(user, service.address, restart)
        after = reader.take()
        reader.close(), user.close()
    stats = service.stats
    assert stats.datagrams + stats.drained + stats.kernel_drops == len(sent) + len(fuzz) + 120
    expected = _offline(models["single"], frames, **bound)
    assert [s for _, s, _ in expected[1100:1103]] == ["held"] * 3
    assert _answers(answers) == expected
    for o in answers + during + after:
        assert all(map(math.isfinite, o.values))
        assert -80 <= o.values[0] <= 80 and 0 <= o.values[1] <= 150
    assert [o.status for o in after] == ["ok"] * 118
    fresh = _offline(models["single"], _reach(120, seed=1)[2:], **bound)
    assert [(o.status, o.values) for o in after] == [(s, v) for _, s, v in fresh]


def test_needed_frames_give_the_same_answers(models):
    frames = _reach(300)
    frames[120:124, 0] = np.nan  # held answers inside the needed span
    module, meta = load_realtime(models["ensemble"])
    full = stream_recording(module, meta, frames, cfg=live_config(meta))
    needed = np.zeros(len(frames), dtype=bool)
    needed[110:160] = True
    part = stream_recording(module, meta, frames, cfg=live_config(meta), needed=needed)
    cols = ["el_x", "el_y", "sd_el_x", "sd_el_y"]
    np.testing.assert_allclose(part.loc[needed, cols], full.loc[needed, cols], atol=1e-9)
    assert part.loc[~needed, "el_x"].isna().all()
    assert part["status"].tolist() == full["status"].tolist()


def test_live_movements_carry_the_causally_filtered_inputs():
    from synergy_elbow.studies.study3.live import frame_index, live_movements

    n = 600
    raw = _reach(n)
    recording = pd.DataFrame(raw, columns=COLUMNS).assign(
        time_s=np.arange(n) / 120.0, el_x=1.0, el_y=2.0
    )
    rows = np.arange(200, 320)
    movements = pd.DataFrame(
        {
            "movement": 0,
            "sample": np.arange(len(rows)),
            "time_s": (rows - 200) / 120.0,
            "onset_s": 200 / 120.0,
            "sh_x": 0.0,
            "sh_y": 0.0,
            "sh_z": 0.0,
            "el_x": 5.0,
            "el_y": 6.0,
        }
    )
    np.testing.assert_array_equal(frame_index(recording, movements, fs_hz=120.0), rows)
    live = live_movements(movements, recording, columns=COLUMNS, rules=LiveRules())
    causal = butterworth_lowpass(raw, cutoff_hz=10.0, order=6, fs_hz=120.0, zero_phase=False)
    np.testing.assert_allclose(live[COLUMNS].to_numpy(), causal[rows], atol=1e-9)
    assert (live["el_x"] == 5.0).all() and (live["el_y"] == 6.0).all()
    shifted = movements.assign(onset_s=200.5 / 120.0)
    with pytest.raises(ValueError, match="off every frame"):
        frame_index(recording, shifted, fs_hz=120.0)
