"""A tree drawn from its kinematics: ``PlanarTree.positions`` gives the momentum map's own ``J`` and ``a`` (its
centres of mass and angles, differentiated) and MuJoCo's hinge axes; the drawing holds the centre of mass at the
origin; the filmstrip names every joint and the GIF has its frames."""

from __future__ import annotations

import numpy as np
import pytest
from tree_cases import CASES, EXAMPLES, problem_of, tree_of

import hoprs
from hoprs import tree_animation

mujoco = pytest.importorskip("mujoco")


@pytest.mark.parametrize("name", list(CASES))
def test_the_positions_give_the_momentum_map(name: str) -> None:
    tree = tree_of(name)
    masses, inertias = np.array(tree.masses), np.array(tree.inertias)
    rng = np.random.default_rng(5)
    for _ in range(5):
        r = rng.uniform(-1.0, 1.0, len(tree.joints))
        centres, angles, _ = tree.positions(r)
        relative = centres - (masses[:, None] * centres).sum(axis=0) / masses.sum()
        inertia, coupling = tree.momentum_map(r)
        assert abs((inertias + masses * (relative**2).sum(axis=1)).sum() - inertia) <= 1e-12 * inertia
        h = 1e-6
        for j in range(len(r)):
            step = np.zeros(len(r))
            step[j] = h
            (up, turned_up, _), (down, turned_down, _) = tree.positions(r + step), tree.positions(r - step)
            moved, turned = (up - down) / (2 * h), (turned_up - turned_down) / (2 * h)
            cross = relative[:, 0] * moved[:, 1] - relative[:, 1] * moved[:, 0]
            assert abs((inertias * turned + masses * cross).sum() - coupling[j]) <= 1e-8 * max(1.0, abs(coupling[j]))
        assert angles[0] == 0.0


@pytest.mark.parametrize("name", list(CASES))
def test_the_hinges_are_where_mujoco_puts_them(name: str) -> None:
    from hoprs import mjcf_tree

    path = f"{EXAMPLES}/{name}.xml"
    model = mujoco.MjModel.from_xml_path(path)
    fields = mjcf_tree.tree_fields(model)
    tree = tree_of(name)
    data = mujoco.MjData(model)
    r = np.random.default_rng(2).uniform(-0.7, 0.7, len(tree.joints))
    data.qpos[:] = model.qpos0
    data.qpos[list(fields["qpos"])] += r
    mujoco.mj_forward(model, data)
    _, _, points = tree.positions(r)
    for j, joint in enumerate(fields["ids"]):
        if tree.kinds[j] == "hinge":
            anchor = data.xanchor[joint]
            np.testing.assert_allclose(points[j], (anchor[2], anchor[0]), rtol=0, atol=1e-12)


def test_the_drawing_holds_the_centre_of_mass_at_the_origin() -> None:
    tree = tree_of("quadruped")
    q = np.array([0.3, -0.5, -0.3, 0.5, 0.7])
    pose = tree_animation.tree_pose(tree, q)
    masses = np.array(tree.masses)
    np.testing.assert_allclose((masses[:, None] * pose["centres"]).sum(axis=0), 0.0, atol=1e-12)
    assert len(pose["bones"]) == 4 + 4 and pose["strokes"] == []  # base to 2 hips, thighs on to knees, 2 rods
    up = pose["up"] - pose["centres"][0]
    np.testing.assert_allclose(up / np.linalg.norm(up), (np.sin(0.7), np.cos(0.7)), atol=1e-12)
    slides = tree_animation.tree_pose(tree_of("tailed_hopper"), np.array([0.2, 0.1, -0.4, 0.0]))
    assert len(slides["strokes"]) == 1 and np.linalg.norm(np.diff(slides["strokes"][0], axis=0)) == pytest.approx(0.1)


def test_the_filmstrip_names_every_joint_and_the_gif_has_its_frames(tmp_path) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    image = pytest.importorskip("PIL.Image")
    result = hoprs.optimize(problem_of("tailed_hopper"), seed=0)
    figure = tree_animation.tree_snapshots_figure(result, count=4)
    titles = [ax.get_title() for ax in figure.axes]
    assert len(titles) == 4 and all("hip" in t and "leg" in t and "tail" in t and "θ" in t for t in titles)
    assert "leg +0.060 m" in titles[0] and "tail +0°" in titles[0]
    path = tree_animation.animate_tree(result, tmp_path / "t.gif", frames=12)
    with image.open(path) as gif:
        assert gif.n_frames == 12
