"""The /metrics endpoint, parsed by the Prometheus client library's own text parser."""

import time
import urllib.error
import urllib.request

import pytest
from prometheus_client.parser import text_string_to_metric_families


def scrape(url: str):
    with urllib.request.urlopen(url, timeout=5) as response:
        assert response.status == 200
        content_type = response.headers["Content-Type"]
        assert content_type.startswith("text/plain; version=0.0.4"), content_type
        text = response.read().decode("utf-8")
    return {family.name: family for family in text_string_to_metric_families(text)}


def value(family, sample_name: str, **labels) -> float:
    for sample in family.samples:
        if sample.name == sample_name and all(sample.labels.get(k) == v for k, v in labels.items()):
            return sample.value
    raise AssertionError(f"no {sample_name} {labels} in {family.samples}")


def test_every_family_parses_and_counts_what_the_daemon_does(daemon):
    first = scrape(daemon.metrics_url)
    # The parser names counter families without their _total suffix.
    for name in [
        "mocap_frames_in",
        "mocap_fusion_seconds",
        "mocap_solve_seconds",
        "mocap_source_crc_failures",
        "mocap_source_resyncs",
        "mocap_source_gaps",
        "mocap_source_reconnects",
        "mocap_source_connected",
        "mocap_store_frames",
        "mocap_store_capacity_frames",
        "mocap_live_subscribers",
        "mocap_build_info",
        "mocap_stream_subscriptions",
    ]:
        assert name in first, f"{name} missing; have {sorted(first)}"
    assert first["mocap_frames_in"].type == "counter"
    assert first["mocap_fusion_seconds"].type == "histogram"
    assert value(first["mocap_source_connected"], "mocap_source_connected", avatar="0") == 1
    assert value(first["mocap_source_crc_failures"], "mocap_source_crc_failures_total", avatar="0") == 0
    # 2 s of frames at 120 Hz, full by now.
    assert value(first["mocap_store_capacity_frames"], "mocap_store_capacity_frames", avatar="0") == 240

    # The counter grows with capture (120 Hz), however busy the machine.
    before = value(first["mocap_frames_in"], "mocap_frames_in_total", avatar="0")
    deadline = time.monotonic() + 10
    while True:
        time.sleep(0.1)
        second = scrape(daemon.metrics_url)
        after = value(second["mocap_frames_in"], "mocap_frames_in_total", avatar="0")
        if after - before >= 30 or time.monotonic() > deadline:
            break
    assert after - before >= 30, (before, after)
    solves = value(second["mocap_solve_seconds"], "mocap_solve_seconds_count", avatar="0")
    inf = value(second["mocap_solve_seconds"], "mocap_solve_seconds_bucket", avatar="0", le="+Inf")
    assert solves == inf and solves >= after - 1


def test_live_subscriptions_are_counted(daemon, pb):
    stream = daemon.stub.SubscribeFrames(pb.SubscribeFramesRequest(avatar_ids=[0]))
    for _ in range(10):
        next(stream)
    families = scrape(daemon.metrics_url)
    assert value(families["mocap_stream_subscriptions"], "mocap_stream_subscriptions") >= 1
    sent = value(families["mocap_stream_frames_sent"], "mocap_stream_frames_sent_total", avatar="0")
    assert sent >= 10
    stream.cancel()


def test_other_paths_are_not_found(daemon):
    base = daemon.metrics_url.rsplit("/", 1)[0]
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(base + "/nothing", timeout=5)
    assert e.value.code == 404
