"""mtof_gym.render and ``mtof render``: the mp4 through the video extra, the PNG without it."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from mtof_gym.cli import main
from mtof_gym.render import VideoUnavailable, check_video_encoder


@pytest.fixture
def params_file(tmp_path, tiny_scenario_file):
    """A params.json of action 0 on the tiny scenario (what ``mtof render`` reads)."""
    path = tmp_path / "params.json"
    kwargs = {"scenario": tiny_scenario_file, "settle": 0.1}
    path.write_text(
        json.dumps({"env_id": "MTOF-Scenario-v1", "env_kwargs": kwargs, "action": [0.0] * 120})
    )
    return path


def _render(params_file, capsys, *extra: str) -> list[str]:
    # An odd frame size: the video pads it to the even size yuv420p needs.
    status = main(["render", str(params_file), "--frames", "2", "--size", "65x49", *extra])
    assert status == 0
    lines = capsys.readouterr().out.splitlines()
    skipped = [line for line in lines if line.startswith("render skipped: ")]
    if skipped:
        pytest.skip(f"no offscreen OpenGL on this machine: {skipped[0]}")
    return lines


def test_render_writes_an_mp4(params_file, capsys):
    check_video_encoder()  # the test extra installs the video extra
    lines = _render(params_file, capsys)
    mp4 = params_file.with_name("render.mp4")
    assert str(mp4) in lines and str(params_file.with_name("render.png")) in lines
    data = mp4.read_bytes()
    assert data[4:8] == b"ftyp"  # an ISO base media (mp4) file
    import imageio.v2 as imageio

    with imageio.get_reader(str(mp4)) as reader:
        frames = [np.asarray(f) for f in reader]
    # The toy scenario's 0.8 s of motion (and 0.1 s of settle) at 30 frames per second.
    assert len(frames) >= 25 and frames[0].shape == (50, 66, 3)


def test_render_without_the_encoder_writes_the_png_and_says_so(params_file, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    with pytest.raises(VideoUnavailable, match=r"pip install 'mtof-gym\[video\]'"):
        check_video_encoder()
    status = main(["render", str(params_file), "--frames", "2", "--size", "65x49"])
    assert status == 0
    lines = capsys.readouterr().out.splitlines()
    notes = [line for line in lines if "video skipped: " in line]
    assert len(notes) == 1 and "mtof-gym[video]" in notes[0]
    assert not params_file.with_name("render.mp4").exists()
    if not any(line.startswith("render skipped: ") for line in lines):
        assert params_file.with_name("render.png").is_file()
