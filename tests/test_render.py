"""The ``rgb_array`` dashboard (a persistent figure, :mod:`ev_srm_env.dashboard`) and a clip
recorded with Gymnasium's ``RecordVideo`` (the ``video`` extra)."""

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401  (registers EVSRM-v1)

pytest.importorskip("matplotlib")


def _drive(env: gym.Env, steps: int) -> None:
    """Step ``env`` with θ_on = −5° and i_ref = 4 A (render_mode does the rendering)."""
    for _ in range(steps):
        env.step(env.unwrapped.physical_to_action(-5.0, 4.0))


def test_axis_limits_change_only_when_the_data_leave_them():
    from ev_srm_env.dashboard import nice_range, widen

    assert widen((0.0, 1.0), 0.2, 0.9) == (0.0, 1.0)  # inside: the cached background holds
    lo, hi = widen((0.0, 1.0), 0.2, 3.0)  # above: only the top moves, a quarter span beyond
    assert lo == 0.0 and hi == pytest.approx(3.0 + 0.25 * 3.0)
    assert nice_range(0.0, 0.55) == nice_range(0.0, 0.93) == pytest.approx((-0.03, 1.03))
    assert nice_range(0.0, 6.2) == pytest.approx((-0.3, 10.3))


@pytest.mark.slow
def test_frames_follow_the_episode_and_a_reset_starts_a_fresh_trace():
    env = gym.make("EVSRM-v1", scenario="ece15", render_mode="rgb_array")
    env.reset(seed=0)
    _drive(env, 10)
    first = env.render()
    again = env.render()
    _drive(env, 10)
    later = env.render()
    assert first.dtype == np.uint8 and first.shape == later.shape == (400, 640, 3)
    assert np.array_equal(first, again)  # the cached background is restored, not drawn over
    assert np.abs(later.astype(int) - first).sum() > 0  # the lines moved on
    speed = env.unwrapped._dashboard.v_line
    assert len(speed.get_xdata()) == 20 and speed.get_xdata()[-1] == pytest.approx(0.1)
    env.reset(seed=1)
    env.render()
    assert len(speed.get_xdata()) == 0  # a fresh history, not the last episode's
    _drive(env, 3)
    env.render()
    assert len(speed.get_xdata()) == 3
    env.close()
    assert env.unwrapped._dashboard is None


@pytest.mark.slow
def test_record_video_writes_a_clip_of_every_frame(tmp_path):
    pytest.importorskip("moviepy")
    import imageio_ffmpeg

    env = gym.wrappers.RecordVideo(
        gym.make("EVSRM-v1", scenario="paper_cycle", render_mode="rgb_array"),
        video_folder=str(tmp_path / "videos"), name_prefix="paper")
    env.reset(seed=0)
    _drive(env, 39)
    env.close()  # ends the recording: writes the clip
    clips = list((tmp_path / "videos").glob("*.mp4"))
    assert [c.name for c in clips] == ["paper-episode-0.mp4"] and clips[0].stat().st_size > 0
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(clips[0]))
    fps = env.metadata["render_fps"]
    assert frames == 40 and seconds == pytest.approx(40 / fps, abs=1.5 / fps)  # reset + 39 steps
