"""The robot as built: reading MJCF robots (hoprs.mjcf) and replaying plans in MuJoCo (hoprs.mujoco).

The replay's references are physics, not the package: the paper's Eq. 3 is exact only for an infinitely heavy
body; for a point foot, a weightless thigh and the hip at the body's centre of mass the motion about the
centre of mass is Eq. 3 with the reduced mass m M / (m + M) (SPEC, "The robot as built").
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hoprs
from hoprs import configfile, mjcf
from hoprs.mujoco import replay

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PAPER = EXAMPLES / "paper_20kg.xml"
PLANAR = EXAMPLES / "paper_20kg_planar.xml"
HEAVY = EXAMPLES / "heavy_thigh.xml"
# The weightless thigh and the point foot of the paper's robot, as MuJoCo must have them (a moving body needs
# a positive mass and inertia).
TINY_MASS, TINY_THIGH_INERTIA, TINY_FOOT_INERTIA = 1e-9, 1e-12, 1e-9


def reduced(m: float, body: float) -> float:
    return m * body / (m + body)


@pytest.fixture(scope="module")
def eq3_plan() -> hoprs.Result:
    """The paper's Sec. 5 plan, made for Eq. 3 (an infinitely heavy body)."""
    return hoprs.optimize()


@pytest.fixture(scope="module")
def reduced_plan() -> hoprs.Result:
    """The Sec. 5 motion planned for the 20 kg robot: Eq. 3 with the reduced mass."""
    return hoprs.optimize(hoprs.Problem(robot=hoprs.Robot(leg_mass=reduced(10.0, 20.0))))


def robot_xml(
    *,
    root: str = '<freejoint name="root"/>',
    base: str = '<inertial pos="0 0 0" mass="20" diaginertia="16.66 16.66 16.66"/>',
    hip: str = '<joint name="hip" type="hinge" axis="0 1 0"/>',
    leg: str = '<joint name="leg" type="slide" axis="0 0 -1" range="0 0.5"/>',
    foot: str = '<inertial pos="0 0 -0.5" mass="10" diaginertia="1e-9 1e-9 1e-9"/>',
    extra: str = "",
    quat: str = "1 0 0 0",
) -> str:
    """The paper's 20 kg robot as MJCF text, with any part replaced."""
    return f"""<mujoco><compiler angle="radian"/><worldbody>
      <body name="base" quat="{quat}">{root}{base}
        <body name="thigh">{hip}
          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
          <body name="foot">{leg}{foot}{extra}</body>
        </body>
      </body></worldbody></mujoco>"""


# --- reading MJCF -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", [PAPER, PLANAR], ids=["free", "planar"])
def test_the_paper_robot_reads_as_intended(path: Path) -> None:
    fields = mjcf.robot_fields(path)
    assert fields["body_mass"] == pytest.approx(20.0, rel=1e-12)
    assert fields["body_inertia"] == pytest.approx(16.66, rel=1e-12)
    assert fields["leg_mass"] == pytest.approx(10.0, rel=1e-12)
    assert fields["upper_leg"] == pytest.approx(0.5, rel=1e-12)
    assert fields["hip"] == pytest.approx((0.0, 0.0), abs=1e-15)
    assert fields["thigh_mass"] == pytest.approx(TINY_MASS, rel=1e-9)
    assert fields["thigh_inertia"] == pytest.approx(TINY_THIGH_INERTIA, rel=1e-9)
    assert fields["foot_inertia"] == pytest.approx(TINY_FOOT_INERTIA, rel=1e-9)
    assert fields["leg_range"] == pytest.approx((0.0, 0.5))
    assert fields["hip_range"] is None


def test_the_heavy_thigh_robot_reads_as_intended() -> None:
    fields = mjcf.robot_fields(HEAVY)
    expected = {
        "body_mass": 30.0,
        "body_inertia": 8.0,
        "thigh_mass": 4.0,
        "thigh_inertia": 0.08,
        "leg_mass": 3.0,
        "foot_inertia": 0.02,
        "upper_leg": 0.45,
    }
    for name, value in expected.items():
        assert fields[name] == pytest.approx(value, rel=1e-12), name
    # The leg points down (-z), so "along" is -z and "across" (turned +90 deg about y from -z) is -x.
    assert fields["hip"] == pytest.approx((0.15, 0.05), abs=1e-15)
    assert fields["thigh_com"] == pytest.approx((0.2, 0.01), abs=1e-15)
    assert fields["hip_range"] == pytest.approx((-1.0, 1.0))
    assert fields["leg_range"] == pytest.approx((0.0, 0.5))


def test_a_model_object_and_mjcf_text_read_like_the_file() -> None:
    text = HEAVY.read_text(encoding="utf-8")
    from_file = mjcf.robot_fields(HEAVY)
    assert mjcf.robot_fields(text) == from_file
    assert mjcf.robot_fields(mujoco.MjModel.from_xml_string(text)) == from_file
    assert mjcf.robot_fields(str(HEAVY)) == from_file


def test_the_fields_do_not_depend_on_how_the_robot_is_posed_in_the_world() -> None:
    """The whole robot turned by 0.7 rad about y at qpos0: every field is in the base's frame, so unchanged."""
    text = HEAVY.read_text(encoding="utf-8")
    half = 0.35
    turned = text.replace('<body name="base">', f'<body name="base" quat="{math.cos(half)} 0 {math.sin(half)} 0">')
    assert turned != text
    a, b = mjcf.robot_fields(text), mjcf.robot_fields(turned)
    for name in a:
        assert np.asarray(b[name], dtype=float) == pytest.approx(np.asarray(a[name], dtype=float), abs=1e-12), name


def test_a_hip_hinge_about_minus_y_turns_psi_around() -> None:
    """With the hinge about -y, psi (positive in the sense of theta, about +y) is minus the joint's angle."""
    fields = mjcf.robot_fields(robot_xml(hip='<joint name="hip" type="hinge" axis="0 -1 0" range="-0.2 0.5"/>'))
    assert fields["hip_range"] == pytest.approx((-0.5, 0.2))


def test_inertias_from_geoms_and_welded_bodies_count() -> None:
    """A base made of a sphere geom (MuJoCo infers its mass and inertia from the density) and a welded 2 kg
    point 0.3 m off along x: one link, combined by the parallel-axis theorem about their common centre of mass."""
    radius, density, point, offset = 0.2, 1000.0, 2.0, 0.3
    base = (
        f'<geom type="sphere" size="{radius}" density="{density}"/>'
        f'<body name="battery" pos="{offset} 0 0"><inertial pos="0 0 0" mass="{point}" diaginertia="1e-6 1e-6 1e-6"/>'
        "</body>"
    )
    fields = mjcf.robot_fields(robot_xml(base=base))
    sphere = density * 4.0 / 3.0 * math.pi * radius**3
    mass = sphere + point
    centre = point * offset / mass
    inertia = 0.4 * sphere * radius**2 + 1e-6 + sphere * centre**2 + point * (offset - centre) ** 2
    assert fields["body_mass"] == pytest.approx(mass, rel=1e-9)
    assert fields["body_inertia"] == pytest.approx(inertia, rel=1e-9)
    # The hip is at the sphere's centre: "across" (-x for a leg along -z) is +centre.
    assert fields["hip"] == pytest.approx((0.0, centre), abs=1e-12)


def test_joints_can_be_named() -> None:
    text = robot_xml(
        hip='<joint name="hip_pitch" type="hinge" axis="0 1 0"/>',
        leg='<joint name="knee" type="slide" axis="0 0 -1"/>',
    )
    assert mjcf.robot_fields(text, hip="hip_pitch", leg="knee") == mjcf.robot_fields(text)
    with pytest.raises(ValueError, match="hip: the model has no joint named 'hip'"):
        mjcf.robot_fields(text, hip="hip")
    with pytest.raises(ValueError, match="leg: joint 'hip_pitch' is a hinge, not a slide"):
        mjcf.robot_fields(text, leg="hip_pitch")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"hip": '<joint name="hip" type="hinge" axis="1 0 0"/>'},
            r"hip: hinge 'hip' has axis \(1, 0, 0\), not along y",
        ),
        ({"hip": '<joint name="hip" type="hinge" axis="0 1 0.01"/>'}, "hip: hinge 'hip' has axis .* not along y"),
        ({"leg": '<joint name="leg" type="slide" axis="0 0.1 -1"/>'}, "leg: slide 'leg' has axis .* out of the x-z"),
        (
            {"base": '<inertial pos="0 0 0" mass="20" fullinertia="16 16.66 14 0.5 0 0"/>'},
            r"body 'base': its products of inertia I_xy = 0\.5",
        ),
        (
            {"foot": '<inertial pos="0 0 -0.5" mass="10" fullinertia="1 1 1 0 0 0.2"/>'},
            "body 'foot': its products of inertia",
        ),
        (
            {
                "extra": '<body name="toe"><joint name="ankle" type="hinge" axis="0 1 0"/>'
                '<inertial pos="0 0 -1" mass="1" diaginertia="1 1 1"/></body>'
            },
            "one hip hinge and one leg slide below its root; found hinge 'hip', slide 'leg', hinge 'ankle'",
        ),
        (
            {"foot": '<inertial pos="0.01 0 -0.5" mass="10" diaginertia="1e-9 1e-9 1e-9"/>'},
            "leg: the foot's centre of mass is -0.01 m off the slide's axis",
        ),
        (
            {"foot": '<inertial pos="0 0.02 -0.5" mass="10" diaginertia="1e-9 1e-9 1e-9"/>'},
            "centres of mass are not in one plane y = const",
        ),
        ({"root": '<joint name="root" type="ball"/>'}, "expected a free joint or a planar root .* found ball 'root'"),
        (
            {
                "root": '<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
                '<joint type="hinge" axis="0 1 0"/>'
            },
            "root: slide .* out of the x-z plane",
        ),
    ],
    ids=[
        "hip-along-x",
        "hip-tilted",
        "slide-out-of-plane",
        "base-product-of-inertia",
        "foot-product-of-inertia",
        "extra-joint",
        "foot-off-axis",
        "foot-off-plane",
        "ball-root",
        "planar-root-out-of-plane",
    ],
)
def test_a_robot_that_is_not_planar_is_refused_saying_why(change: dict[str, str], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        mjcf.robot_fields(robot_xml(**change))


def test_a_robot_with_equality_constraints_is_refused() -> None:
    text = robot_xml().replace("</worldbody>", '</worldbody><equality><joint joint1="leg" joint2="hip"/></equality>')
    with pytest.raises(ValueError, match=r"the model has 1 equality constraint\(s\)"):
        mjcf.robot_fields(text)


def test_bad_sources_are_refused() -> None:
    with pytest.raises(TypeError, match=r"model must be a path, MJCF text or a mujoco\.MjModel, got int"):
        mjcf.robot_fields(3)
    with pytest.raises(FileNotFoundError):
        mjcf.robot_fields("no/such/robot.xml")


def test_without_mujoco_the_error_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ImportError, match=r"pip install 'hoprs\[mujoco\]'"):
        mjcf.robot_fields(PAPER)


# --- replaying plans ----------------------------------------------------------------------------------------


def test_the_eq3_plan_misses_on_a_20_kg_body_by_what_the_reduced_mass_says(eq3_plan: hoprs.Result) -> None:
    """Eq. 3 ignores the body's own motion: on a 20 kg body the paper's plan lands about 3.7 deg short, and
    exactly where Eq. 3 with the reduced mass takes the same controls."""
    run = replay(eq3_plan, PAPER)
    assert math.degrees(run.theta_error) == pytest.approx(-3.73, abs=0.02)
    physics = hoprs.Problem(robot=hoprs.Robot(leg_mass=reduced(10.0, 20.0)))
    predicted = hoprs.simulate(physics, eq3_plan.params).final_state[2] - eq3_plan.problem.target[2]
    assert run.theta_error == pytest.approx(predicted, abs=1e-6)
    # The servos did their part: psi and l land where the plan does.
    assert np.abs(run.landing_error[:2]).max() < 1e-6
    assert run.tracking_error.max() < 1e-5


@pytest.mark.parametrize("path", [PAPER, PLANAR], ids=["free", "planar"])
def test_the_plan_for_the_reduced_mass_lands_on_the_20_kg_robot(reduced_plan: hoprs.Result, path: Path) -> None:
    run = replay(reduced_plan, path)
    assert np.abs(run.landing_error).max() < 1e-6
    assert run.q[0] == pytest.approx(reduced_plan.problem.start, abs=1e-15)
    assert run.planned[-1] == pytest.approx(reduced_plan.final_state, abs=1e-9)


def test_a_heavier_body_misses_less(eq3_plan: hoprs.Result) -> None:
    """The miss falls towards zero as the body grows heavier (Eq. 3 is the limit M -> infinity)."""
    text = PAPER.read_text(encoding="utf-8")
    misses = [replay(eq3_plan, text.replace('mass="20"', f'mass="{mass:g}"')).theta_error for mass in (20, 100, 1e9)]
    assert misses[0] < misses[1] < 0
    assert abs(misses[2]) < 1e-6


def test_the_momentum_of_the_plan_is_the_robots(reduced_plan: hoprs.Result) -> None:
    """A plan for a robot that spins (L0 != 0) lands in MuJoCo too: the replay starts it with that momentum
    about the centre of mass and none in translation, on either kind of root."""
    robot = hoprs.Robot(leg_mass=reduced(10.0, 20.0), momentum=0.3)
    plan = hoprs.optimize(hoprs.Problem(robot=robot))
    for path in (PAPER, PLANAR):
        assert np.abs(replay(plan, path).landing_error).max() < 1e-6
    # Without the momentum the same controls turn the body differently.
    still = hoprs.simulate(hoprs.Problem(robot=hoprs.Robot(leg_mass=reduced(10.0, 20.0))), plan.params)
    assert abs(still.final_state[2] - plan.final_state[2]) > 0.05


def test_the_replay_leaves_the_model_alone(reduced_plan: hoprs.Result) -> None:
    model = mujoco.MjModel.from_xml_path(str(PAPER))
    before = (model.opt.timestep, model.opt.integrator, model.opt.disableflags, model.jnt_stiffness.copy())
    replay(reduced_plan, model, timestep=2e-4)
    after = (model.opt.timestep, model.opt.integrator, model.opt.disableflags, model.jnt_stiffness.copy())
    assert before[:3] == after[:3]
    assert np.array_equal(before[3], after[3])


def test_replay_refuses_bad_input(reduced_plan: hoprs.Result) -> None:
    with pytest.raises(TypeError, match=r"result must be a hoprs\.Result or hoprs\.Trajectory, got str"):
        replay("result.npz", PAPER)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"timestep must be finite and > 0, got -0\.001"):
        replay(reduced_plan, PAPER, timestep=-1e-3)
    with pytest.raises(ValueError, match="bandwidth must be finite and > 0, got nan"):
        replay(reduced_plan, PAPER, bandwidth=float("nan"))


# --- planning for the robot as built ------------------------------------------------------------------------


def variant(path: Path, *changes: tuple[str, str]) -> str:
    """The MJCF text of ``path`` with each ``(old, new)`` of ``changes`` replaced."""
    text = path.read_text(encoding="utf-8")
    for old, new in changes:
        assert old in text, old
        text = text.replace(old, new)
    return text


PLANAR_ROOT = (
    '<joint name="root_x" type="slide" axis="1 0 0"/><joint name="root_z" type="slide" axis="0 0 1"/>'
    '<joint name="root_pitch" type="hinge" axis="0 -1 0"/>'
)
ROBOTS = {
    "paper-20kg-free": PAPER.read_text(encoding="utf-8"),
    "paper-20kg-planar": PLANAR.read_text(encoding="utf-8"),
    "paper-8kg-free": variant(PAPER, ('mass="20"', 'mass="8"')),
    "heavy-thigh-free": HEAVY.read_text(encoding="utf-8"),
    # The heavy thigh on a planar root whose hinge turns about -y, with the hip about -y too.
    "heavy-thigh-planar-mirrored-joints": variant(
        HEAVY,
        ('<freejoint name="root"/>', PLANAR_ROOT),
        ('axis="0 1 0" range="-1 1"', 'axis="0 -1 0" range="-1 1"'),
    ),
    # The heavy thigh with its leg along +x at psi = 0 (the whole robot drawn a quarter turn round).
    "heavy-thigh-leg-along-x": variant(
        HEAVY, ('<body name="base">', '<body name="base" quat="0.7071067811865476 0 -0.7071067811865476 0">')
    ),
}


def test_the_replay_does_not_depend_on_how_the_robot_is_modelled(eq3_plan: hoprs.Result) -> None:
    """The heavy-thigh robot on a free root, on a planar root with its hinges about -y, and turned a quarter
    round at qpos0 is one physical robot: the same plan lands it in the same place, whatever the plan."""
    names = ("heavy-thigh-free", "heavy-thigh-planar-mirrored-joints", "heavy-thigh-leg-along-x")
    runs = [replay(eq3_plan, ROBOTS[name]) for name in names]
    assert abs(runs[0].theta_error) > 1e-2
    for run in runs[1:]:
        assert run.q == pytest.approx(runs[0].q, abs=1e-7)


def test_from_mjcf_gives_the_fields_and_the_joint_ranges_as_limits() -> None:
    robot = hoprs.Robot.from_mjcf(HEAVY)
    fields = mjcf.robot_fields(HEAVY)
    for name in ("body_mass", "body_inertia", "hip", "thigh_mass", "thigh_inertia", "thigh_com", "leg_mass"):
        assert getattr(robot, name) == fields[name], name
    assert robot.foot_inertia == fields["foot_inertia"]
    assert robot.upper_leg == fields["upper_leg"]
    assert robot.limits == hoprs.Limits(hip=(-1.0, 1.0), leg=(0.0, 0.5))


def test_the_20_kg_robot_plans_as_eq3_with_the_reduced_mass(reduced_plan: hoprs.Result) -> None:
    """A point foot, a weightless thigh and the hip at the body's centre of mass: the multibody model is Eq. 3
    with the reduced mass (up to the 1e-9 kg thigh MuJoCo needs)."""
    plan = hoprs.optimize(hoprs.Problem(robot=hoprs.Robot.from_mjcf(PAPER)))
    assert plan.energy == pytest.approx(reduced_plan.energy, rel=1e-6)
    assert plan.q == pytest.approx(reduced_plan.q, abs=1e-6)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_a_plan_for_the_robot_as_built_lands_in_mujoco(name: str, eq3_plan: hoprs.Result) -> None:
    text = ROBOTS[name]
    plan = hoprs.optimize(hoprs.Problem(robot=hoprs.Robot.from_mjcf(text)))
    assert plan.ok, plan.status_line
    run = replay(plan, text)
    assert np.abs(run.landing_error).max() < 1e-5, run.describe()
    # The paper's plan, which ignores the body's motion, does not land: the replay tells the two apart.
    assert abs(replay(eq3_plan, text).theta_error) > 1e-2


# --- the command line ---------------------------------------------------------------------------------------


def test_hoprs_replay_prints_the_landing_error_and_exits_1_on_a_miss(
    eq3_plan: hoprs.Result, reduced_plan: hoprs.Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hoprs.cli import main

    missed, landed = eq3_plan.save(tmp_path / "eq3.npz"), reduced_plan.save(tmp_path / "reduced.npz")
    assert main(["replay", str(landed), "--mjcf", str(PAPER)]) == 0
    out = capsys.readouterr().out
    theta = next(line for line in out.splitlines() if line.startswith("theta"))
    assert abs(float(theta.split("error")[1].split()[0])) < 1e-6
    assert main(["replay", str(missed), "--mjcf", str(PAPER)]) == 1
    captured = capsys.readouterr()
    theta = next(line for line in captured.out.splitlines() if line.startswith("theta"))
    assert math.degrees(float(theta.split("error")[1].split()[0])) == pytest.approx(-3.73, abs=0.02)
    assert "replay missed the target: theta by 0.065" in captured.err
    # A generous tolerance accepts the same miss.
    assert main(["replay", str(missed), "--mjcf", str(PAPER), "--tolerance", "0.1"]) == 0


def test_hoprs_replay_refuses_a_robot_that_is_not_planar(
    reduced_plan: hoprs.Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hoprs.cli import main

    robot = tmp_path / "tilted.xml"
    robot.write_text(robot_xml(hip='<joint name="hip" type="hinge" axis="1 0 0"/>'), encoding="utf-8")
    assert main(["replay", str(reduced_plan.save(tmp_path / "r.npz")), "--mjcf", str(robot)]) == 2
    assert "hoprs: error: hip: hinge 'hip' has axis (1, 0, 0), not along y" in capsys.readouterr().err


# --- configuration files --------------------------------------------------------------------------------------


def test_a_configuration_file_reads_its_robot_from_mjcf_relative_to_itself(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    config = configfile.load(EXAMPLES / "heavy_thigh.toml")
    assert config.problem.robot == hoprs.Robot.from_mjcf(HEAVY)


def test_limits_given_in_the_file_override_the_joints_ranges() -> None:
    text = f'[robot]\nmjcf = "{HEAVY}"\nmomentum = 0.25\n[limits]\nleg = [0.0, 0.4]\nspeed = [2.0, 1.0]\n'
    robot = configfile.loads(text).problem.robot
    assert robot.limits == hoprs.Limits(hip=(-1.0, 1.0), leg=(0.0, 0.4), speed=(2.0, 1.0))
    assert robot.momentum == 0.25
    assert robot.body_mass == 30.0


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        (f'mjcf = "{HEAVY}"\nbody_mass = 3.0', r"\[robot\] body_mass: comes from the MJCF file"),
        (f'mjcf = "{HEAVY}"\nhip_joint = 3', r"\[robot\] hip_joint: expected a string, got an integer"),
        (f'mjcf = "{HEAVY}"\nhip_joint = "knee"', r"\[robot\] mjcf: .*heavy_thigh.xml: hip: the model has no joint"),
        ('mjcf = "nowhere.xml"', r"\[robot\] mjcf: no such file nowhere.xml"),
        (f'mjcf = "{HEAVY}"\nmomentum = "fast"', r"\[robot\] momentum: expected a float, got a string"),
    ],
    ids=["field-of-the-file", "joint-not-a-string", "no-such-joint", "no-such-file", "momentum-not-a-float"],
)
def test_a_bad_mjcf_robot_table_is_refused_naming_the_key(robot: str, message: str) -> None:
    with pytest.raises(configfile.ConfigError, match=message):
        configfile.loads(f"[robot]\n{robot}\n", "robot.toml")


def test_hoprs_run_plans_for_the_mjcf_robot_and_the_plan_lands(tmp_path: Path) -> None:
    from hoprs.cli import main

    out = tmp_path / "heavy"
    assert main(["run", str(EXAMPLES / "heavy_thigh.toml"), "--out", str(out), "--no-progress"]) == 0
    # The configuration written beside the result holds the robot's fields, read back to the same robot.
    assert configfile.load(out / "config.toml").problem.robot == hoprs.Robot.from_mjcf(HEAVY)
    assert main(["replay", str(out / "result.npz"), "--mjcf", str(HEAVY), "--tolerance", "1e-5"]) == 0


@pytest.mark.parametrize("name", ["heavy-thigh-free", "heavy-thigh-planar-mirrored-joints", "heavy-thigh-leg-along-x"])
def test_a_spinning_plan_from_a_turned_start_lands_however_the_robot_is_modelled(name: str) -> None:
    """The start state (psi, l, theta != 0) and the momentum are set through the root and the joints, whatever
    their axes' senses and the robot's pose at qpos0."""
    text = ROBOTS[name]
    robot = dataclasses.replace(hoprs.Robot.from_mjcf(text), momentum=-0.4)
    plan = hoprs.optimize(hoprs.Problem(robot=robot, start=(0.1, 0.05, 0.3), target=(-0.5, 0.2, 0.1)))
    run = replay(plan, text)
    assert run.q[0] == pytest.approx((0.1, 0.05, 0.3), abs=1e-15)
    assert np.abs(run.landing_error).max() < 1e-5, run.describe()
