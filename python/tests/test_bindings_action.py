"""Active inference through the bindings: rhi.run_closed_loop and rhi.run_reaching.

The clamped force's direction is an invariant of SPEC.md ("Action (active inference)"):
under synchronous stroking the belief drifts toward the fake arm, the action asks the
motors to follow it, and the clamp resists, so the horizontal end-effector force (the
requested torques through the Jacobian) points toward the fake arm. With the action off
the row is `Lab.run_trial`'s; bad action values raise `rhi.ConfigError` naming the key.
"""

from __future__ import annotations

import numpy as np
import pytest

import rhi


@pytest.fixture(scope="module")
def lab():
    # 7 s: 5 s settle + 2 s of synchronous stroking.
    return rhi.Lab({"trial": {"duration_s": 7.0}})


def test_the_clamped_force_points_toward_the_fake_arm_under_synchronous_stroking(lab):
    forces = []
    for seed in (1, 2, 3):
        row, steps = rhi.run_closed_loop(
            lab, 15.0, seed=seed, action={"enabled": True, "clamped": True}, record=True
        )
        assert row["action"] is True and row["clamped"] is True
        # Clamped, the arm does not move.
        assert row["true_displacement_cm"] == 0.0
        ee = steps["end_effector_m"]
        assert np.all(ee == ee[0])
        # The controller asked for torques once the action was on.
        assert np.abs(steps["torques_nm"]).max() > 0.0
        forces.append(row["force_toward_fake_n"])
    assert all(f > 0.0 for f in forces), forces


def test_action_off_is_the_perceptual_trial(lab):
    row, steps = rhi.run_closed_loop(lab, 15.0, seed=1)
    assert steps is None
    plain, _ = lab.run_trial(15.0, seed=1, record=False)
    for key, value in plain.items():
        if isinstance(value, float) and np.isnan(value):
            assert np.isnan(row[key]), key
        else:
            assert row[key] == value, key
    assert row["action"] is False


@pytest.mark.parametrize(
    "action, key",
    [
        ({"enabled": True, "gain": -1.0}, "action.gain"),
        ({"enabled": True, "gain": 1e6}, "action.gain"),
        ({"enabled": True, "max_velocity_rad_s": [1.0, 1.0]}, "action.max_velocity_rad_s"),
        ({"enabled": True, "goal_gain": 100.0}, "action.goal_gain"),
    ],
)
def test_bad_action_values_raise_the_config_error(lab, action, key):
    with pytest.raises(rhi.ConfigError, match=key.replace(".", r"\.")):
        rhi.run_closed_loop(lab, 15.0, action=action)


def test_an_unknown_action_key_is_a_type_error(lab):
    with pytest.raises(TypeError, match="speed"):
        rhi.run_closed_loop(lab, 15.0, action={"speed": 1.0})


def test_reaching_returns_its_outcome_and_record(lab):
    outcome, steps = rhi.run_reaching(lab, duration_s=1.0, record=True)
    assert outcome["start_distance_cm"] == pytest.approx(10.0, abs=1e-9)
    assert steps["time_s"].shape == (20,)
    assert steps["command_rad_s"].shape == (20, 3)
    assert np.abs(steps["command_rad_s"]).max() <= np.pi
    with pytest.raises(rhi.ConfigError, match="goal"):
        rhi.run_reaching(lab, goal_px=[1.0, 2.0], goal_offset_m=[0.1, 0.0, 0.0])
    with pytest.raises(rhi.ConfigError, match="action.goal_gain"):
        rhi.run_reaching(lab, action={"goal_gain": -1.0})


def test_reaching_with_the_second_order_belief_from_python(lab):
    """The second-order keys cross the boundary as a nested dict: from the encoders a joint
    goal reaches within 1 cm before 5 s and holds (seed 20, a case the Rust tests do not
    use), the commands within ±5 °/s (the belief's velocity limit); the first-order belief
    with the same goal does not; a variance that makes x̂′ overshoot raises the key."""
    home = rhi.run_reaching(lab, duration_s=0.05, record=True)[1]["joints_rad"][0]
    goal = home + np.array([-0.1, 0.1, -0.1])
    action = {"sigma_p": [0.1, 0.1, 0.1], "saturation": "icub-configs", "second_order": {}}
    outcome, steps = rhi.run_reaching(
        lab, action=action, seed=20, goal_joint_rad=goal, duration_s=10.0,
        belief_from_encoders=True, record=True,
    )
    t0 = outcome["reached_at_s"]
    assert t0 is not None and t0 < 5.0, outcome
    after = (steps["time_s"] >= t0) & (steps["time_s"] <= t0 + 5.0)
    distance = np.linalg.norm(steps["end_effector_m"][after] - np.asarray(outcome["goal_m"]), axis=1)
    assert distance.max() <= 0.01
    assert np.abs(steps["command_rad_s"]).max() <= np.deg2rad(5.0) + 1e-12
    first, _ = rhi.run_reaching(
        lab, seed=20, goal_joint_rad=goal, duration_s=10.0, belief_from_encoders=True
    )
    assert first["reached_at_s"] is None or first["reached_at_s"] >= 5.0
    with pytest.raises(rhi.ConfigError, match=r"action\.second_order\.sigma_dynamics"):
        rhi.run_reaching(lab, action={"second_order": {"sigma_dynamics": 0.01}})


def test_the_closed_loop_log_read_by_the_official_mcap_reader(lab, tmp_path):
    """The action's topics in the log (active inference), read with the official `mcap` reader and
    validated with `jsonschema` against the schemas the log carries; the logged clamped
    forces average to the row's force, and the logged commands stay within the UR5's
    velocity limit (π rad/s)."""
    import json

    import jsonschema
    from mcap.reader import make_reader

    path = tmp_path / "closed.mcap"
    row, _ = rhi.run_closed_loop(
        lab, 15.0, seed=1, action={"enabled": True, "clamped": True}, mcap=path
    )
    messages: dict[str, list[dict]] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if not channel.topic.startswith("/action/"):
                continue
            assert channel.message_encoding == "json"
            validator = jsonschema.Draft7Validator(json.loads(schema.data))
            data = json.loads(message.data)
            validator.validate(data)
            messages.setdefault(channel.topic, []).append(data)
    assert set(messages) == {"/action/command", "/action/torques", "/action/end_effector"}
    assert len(messages["/action/command"]) == len(messages["/action/torques"]) > 0
    for m in messages["/action/command"]:
        assert max(abs(a) for a in m["command_rad_s"]) <= np.pi
    forces = [
        m["force_toward_fake_n"]
        for m in messages["/action/end_effector"]
        if m["force_toward_fake_n"] is not None
    ]
    assert forces and np.mean(forces) == pytest.approx(row["force_toward_fake_n"], rel=1e-12)
    assert np.mean(forces) > 0.0


def test_keys_left_out_of_a_default_configuration_are_taken_from_a_dict():
    # The `[action]` table and `world.noise.own_hand_miss_rate` are serialised only away
    # from their defaults (so configurations without them hash as before); a dict still
    # sets them, as a study file does.
    short = {"duration_s": 2.0, "settle_s": 0.5}
    lab = rhi.Lab(
        {
            "trial": short,
            "world": {"noise": {"own_hand_miss_rate": 0.25}},
            "action": {"gain": 1.5, "second_order": {"sigma_dynamics": 0.3}},
        }
    )
    assert lab.config["world"]["noise"]["own_hand_miss_rate"] == 0.25
    assert lab.config["action"]["gain"] == 1.5
    assert lab.config["action"]["second_order"]["sigma_dynamics"] == 0.3
    # A misspelt one is still refused, naming every key the table takes.
    with pytest.raises(TypeError, match=r"own_hand_miss_ratez.*`own_hand_miss_rate`"):
        rhi.Lab({"trial": short, "world": {"noise": {"own_hand_miss_ratez": 0.25}}})
    with pytest.raises(TypeError, match=r"action\.gainz.*`saturation`"):
        rhi.Lab({"trial": short, "action": {"gainz": 1.0}})
    # A bad value of such a key is a ConfigError naming it.
    with pytest.raises(rhi.ConfigError, match=r"world\.noise\.own_hand_miss_rate"):
        rhi.Lab({"trial": short, "world": {"noise": {"own_hand_miss_rate": 1.5}}})
