"""The 3-D animation (phmassage.animation): scene, meshes, offline page, GIF, CLI and Python API.

The default run (pressing, lying, 10 s) is simulated once with ``animate=True``; its page must hold
no URL, every saved frame, and open without error in headless Chromium (skipped where none is
installed; ``node --check`` parses the inline script where node is); its GIF has ≥ 50 frames.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from tests.helpers import assert_close

from phmassage.animation import (
    AnimationScene,
    SceneMesh,
    animation_html,
    build_scene,
    load_run,
    show_animation,
    write_animation,
)
from phmassage.animation.mesh import TriangleMesh, box, capsule, cylinder, slab, sphere, surface_mesh
from phmassage.animation.page import force_scale
from phmassage.cli import main
from phmassage.contact.surfaces import Capsule, Ellipsoid, Plane, Sphere
from phmassage.errors import ParameterError, ResourceError
from phmassage.tasks.run import run_task

CHROMIUM = next(
    (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
)
NODE = shutil.which("node")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The default `phmassage run` (pressing, lying, controller A, 10 s) with animate=True."""
    folder = tmp_path_factory.mktemp("anim") / "pressing-lying"
    analysis = run_task(out=folder, plots=False, animate=True)
    return folder, analysis


@pytest.fixture(scope="module")
def loaded(default_run):
    return load_run(default_run[0])


def _payload(page: str) -> dict:
    block = re.search(r'<script type="application/json" id="phm-data">(.*?)</script>', page, re.S)
    return json.loads(block.group(1))


def _script(page: str) -> str:
    return re.search(r"<script>\n(.*?)</script>", page, re.S).group(1)


def _browser_body(path) -> str:
    """The <body> tag of the page after it ran in headless Chromium (the page marks itself)."""
    out = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=3000", "--dump-dom",
         path.resolve().as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    tag = re.search(r"<body[^>]*>", out.stdout)
    assert tag is not None, f"no DOM from chromium:\n{out.stderr[-2000:]}"
    return tag.group(0)


# ---------------------------------------------------------------- meshes
@pytest.mark.parametrize(
    "mesh, volume, rel",
    [
        (box((0.1, 0.2, 0.3)), 0.006, 1e-12),
        (cylinder(0.1, 0.4, 64), np.pi * 0.01 * 0.4, 0.005),
        (sphere(0.1, 64, 32), 4.0 / 3.0 * np.pi * 1e-3, 0.01),
        (capsule(0.1, 0.2, 64, 16), np.pi * 0.01 * 0.2 + 4.0 / 3.0 * np.pi * 1e-3, 0.01),
        (slab((0.0, 0.3), (0.0, 0.2), 0.05, 6), 0.003, 1e-12),
        (surface_mesh(Ellipsoid((0.3, 0.2, 0.1))), 4.0 / 3.0 * np.pi * 0.006, 0.02),
        (surface_mesh(Capsule(0.1, 0.1)), np.pi * 0.01 * 0.2 + 4.0 / 3.0 * np.pi * 1e-3, 0.02),
        (surface_mesh(Sphere(0.2)), 4.0 / 3.0 * np.pi * 0.008, 0.02),
    ],
)
def test_meshes_are_closed_outward_and_of_the_right_volume(mesh: TriangleMesh, volume, rel):
    """Oracle: every directed edge appears once and its reverse once (closed, consistently oriented);
    the signed volume is the solid's (positive: outward), to the polygon's deficit."""
    edges = np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]])
    as_set = {tuple(e) for e in edges.tolist()}
    assert len(as_set) == len(edges)
    assert all((b, a) in as_set for a, b in as_set)
    assert mesh.signed_volume() == pytest.approx(volume, rel=rel)


def test_plane_patch_top_is_the_surface():
    """Oracle: Plane is z = 0 of its frame; the patch's top grid lies on it, the body below."""
    m = surface_mesh(Plane(), extent=(-0.1, 0.2, -0.3, 0.1), thickness=0.04)
    assert m.vertices[:, 2].max() == 0.0 and m.vertices[:, 2].min() == -0.04
    assert_close(m.vertices[:, :2].min(axis=0), [-0.1, -0.3]) and m.vertices[:, 0].max() == 0.2


def test_force_scale_is_round_and_fits():
    """Oracle: a 29 N peak at ~15 cm gives 20 N per 10 cm (the next of 1, 2, 5 × 10^k)."""
    scene = AnimationScene(
        t=np.zeros(1), meshes=(), track_names=(), poses=np.zeros((1, 0, 4, 4)),
        contact_point=np.zeros((1, 3)), force=np.array([[0.0, 0.0, 29.0]]), in_contact=np.ones(1, bool),
        normal_force=np.full(1, 29.0),
    )  # fmt: skip
    scale, legend = force_scale(scene)
    assert legend == "10 cm = 20 N" and scale == pytest.approx(0.005)


# ---------------------------------------------------------------- scene
@pytest.mark.slow
def test_scene_follows_the_saved_states(loaded, default_run):
    """Oracles: the head track is the arm's own head pose of the saved q; the contact point lies on
    the body's plane at its saved pose; in contact the force's normal part is the report's f_n."""
    scenario, result = loaded
    analysis = default_run[1]
    scene = build_scene(scenario, result, analysis=analysis)
    assert scene.n_frames == result.t.size and scene.stride == 1 and scene.n_saved == result.t.size
    arm = scenario.network.components["arm"]
    head = scene.track_names.index("head")
    q = result.state("arm.q")
    for i in (0, 250, result.t.size - 1):
        assert_close(scene.poses[i, head], arm.head_pose(q[i]), atol=1e-12)
    body = scene.poses[:, scene.track_names.index("body")]
    local_z = np.einsum("ni,ni->n", body[:, :3, 2], scene.contact_point - body[:, :3, 3])
    assert_close(local_z, 0.0, atol=1e-12)
    c = scene.in_contact
    assert c.sum() > 0.5 * c.size
    assert_close(np.einsum("ni,ni->n", scene.force[c], body[c, :3, 2]), analysis.normal_force[c], rtol=1e-9)
    assert np.all(scene.force[~c] == 0.0)


@pytest.mark.slow
def test_decimation_keeps_the_last_frame_and_says_so(loaded):
    scenario, result = loaded
    scene = build_scene(scenario, result, max_frames=101)
    # 1003 samples (1001 and two at each event): stride ⌈1002 / 100⌉ = 11, and the last sample
    assert scene.stride == 11 and scene.n_frames == 93 and scene.t[-1] == result.t[-1]
    assert_close(scene.t[:-1], result.t[::11])
    assert any("decimated" in note for note in scene.notes)


def test_other_robots_and_bodies(tmp_path):
    """A UR5 (stand-ins) pressing a sphere, through the generic (network, result) form; oracle:
    the head track equals the arm's head pose, the contact point lies on the sphere."""
    pytest.importorskip("example_robot_data")
    from phmassage.components.arm import ArmParams, FlexibleJointArm
    from phmassage.components.controller import ImpedanceController
    from phmassage.components.human import HumanBody, HumanParams
    from phmassage.components.interface import ContactInterface
    from phmassage.network import NetworkBuilder
    from phmassage.simulate import simulate

    ur5 = FlexibleJointArm.from_example_robot_data(
        "ur5", ArmParams(np.full(6, 2e3), np.full(6, 0.5), np.full(6, 2.0), head_frame="tool0")
    )
    q0 = np.array([0.0, -1.2, 1.6, -1.9, -1.57, 0.0])
    support = np.eye(4)
    support[:3, 3] = ur5.head_pose(q0)[:3, 3] - [0.0, 0.0, 0.1 + 0.02 - 0.002]  # 2 mm into the ball
    ball = Sphere(0.1)
    b = NetworkBuilder()
    b.add("robot", ur5)
    b.add(
        "ctrl",
        ImpedanceController(ur5, "A", stiffness=np.full(6, 300.0), damping=np.full(6, 10.0), reference=q0),
    )
    b.add("patient", HumanBody(HumanParams(20.0, [4e3] * 3, [200.0] * 3, support, surface=ball)))
    b.add("touch", ContactInterface(ball, head_radius=0.02))
    wiring = [
        ("ctrl.motor", "robot.motor"),
        ("robot.tool", "touch.head"),
        ("patient.surface", "touch.hum"),
        ("robot.joint_state", "ctrl.joint_state"),
        ("robot.head_pose", "touch.head_pose"),
        ("patient.surface_pose", "touch.surface_pose"),
    ]
    for a, c in wiring:
        b.connect(a, c)
    net = b.build()
    x0 = net.initial_state()
    x0[net.component_slice("robot")] = ur5.rest_state(q0)
    result = simulate(net, (0.0, 0.05), x0, mode0=net.initial_mode(x0), max_step=0.01, save_dt=0.01)
    files = write_animation((net, result), out=tmp_path, gif=False)
    scene = files.scene
    assert any("stand in" in note for note in scene.notes)
    head = scene.track_names.index("head")
    assert_close(scene.poses[-1, head], ur5.head_pose(result.state("robot.q")[-1]), atol=1e-12)
    centre = scene.poses[:, scene.track_names.index("body"), :3, 3]
    assert_close(np.linalg.norm(scene.contact_point - centre, axis=1), 0.1, atol=1e-12)
    assert "http" not in files.html.read_text()


@pytest.mark.slow
def test_scene_errors_name_the_argument(loaded, tmp_path):
    scenario, result = loaded
    with pytest.raises(ParameterError, match="`source`"):
        build_scene(object(), result)
    with pytest.raises(ParameterError, match="`max_frames`"):
        build_scene(scenario, result, max_frames=1)
    with pytest.raises(ParameterError, match="`out` is required"):
        write_animation((scenario, result))
    with pytest.raises(ResourceError, match="`result_dir`"):
        load_run(tmp_path)
    with pytest.raises(ParameterError, match="`source`"):
        write_animation(42, out=tmp_path)
    with pytest.raises(TypeError, match="frames_max"):  # an unknown keyword is refused
        write_animation((scenario, result), out=tmp_path, frames_max=3)
    with pytest.raises(TypeError, match="scene options"):
        write_animation(build_scene(scenario, result, max_frames=5), out=tmp_path, max_frames=3)


# ---------------------------------------------------------------- page and GIF of the default run
@pytest.mark.slow
def test_page_is_offline_and_holds_every_saved_frame(default_run, loaded):
    """Acceptance (issue 18): no external script or stylesheet, indeed no URL at all; the data
    block holds one frame per saved sample (no decimation by default)."""
    folder, _ = default_run
    page = (folder / "animation.html").read_text()
    for needle in ("http:", "https:", "src=", "href=", "<link", "@import", "url(", "//cdn", "fetch("):
        assert needle not in page, needle
    data = _payload(page)
    n = loaded.result.t.size
    assert len(np.frombuffer(__import__("base64").b64decode(data["t"]), "<f4")) == n
    poses = np.frombuffer(__import__("base64").b64decode(data["poses"]), "<f4")
    assert poses.size == n * data["n_tracks"] * 12 and data["stride"] == 1 and data["n_saved"] == n


@pytest.mark.skipif(NODE is None, reason="node is not installed")
@pytest.mark.slow
def test_inline_script_parses(default_run, tmp_path):
    """The inline player parses as JavaScript (`node --check`); a broken copy does not."""
    script = _script((default_run[0] / "animation.html").read_text())
    good, bad = tmp_path / "player.js", tmp_path / "broken.js"
    good.write_text(script)
    bad.write_text(script.replace("function render(i) {", "function render(i) {{", 1))
    assert subprocess.run([NODE, "--check", str(good)], capture_output=True).returncode == 0
    assert subprocess.run([NODE, "--check", str(bad)], capture_output=True).returncode != 0


@pytest.mark.skipif(CHROMIUM is None, reason="no headless Chromium installed")
@pytest.mark.slow
def test_page_opens_without_error_in_headless_chromium(default_run, loaded, tmp_path):
    """Acceptance: the page draws its first, middle and last frames and reports ok, every frame
    counted; the same check catches an error (a page whose data is cut short)."""
    body = _browser_body(default_run[0] / "animation.html")
    assert 'data-status="ok"' in body and "data-error" not in body, body
    assert f'data-frames="{loaded.result.t.size}"' in body
    page = (default_run[0] / "animation.html").read_text()
    broken = tmp_path / "broken.html"
    broken.write_text(page.replace('"meshes":', '"meshes_missing":', 1))
    body = _browser_body(broken)
    assert "data-error" in body and 'data-status="ok"' not in body, body


@pytest.mark.slow
def test_gif_has_at_least_50_frames(default_run):
    """Acceptance: animation.gif has ≥ 50 frames (100 by default), at the default size."""
    from PIL import Image

    with Image.open(default_run[0] / "animation.gif") as im:
        assert im.n_frames == 100 and im.size == (480, 360)


def test_gif_refuses_fewer_than_50_frames(tmp_path):
    """Oracle: `write_gif` takes an integer ≥ 50 frames (MIN_GIF_FRAMES) and a size of two
    positive integers; anything else is a ParameterError naming the argument (no scene needed:
    the check comes first)."""
    from phmassage.animation import write_gif

    for n_frames in (20, 49, 60.0, True):
        with pytest.raises(ParameterError, match="`n_frames` must be an integer of at least 50"):
            write_gif(None, tmp_path / "a.gif", n_frames=n_frames)
    for size in ((480,), (0, 360), (480.5, 360), "big"):
        with pytest.raises(ParameterError, match="`size`"):
            write_gif(None, tmp_path / "a.gif", size=size)
    assert not list(tmp_path.iterdir())


def test_write_animation_checks_before_writing(tmp_path):
    """Audit finding: `write_animation(..., gif_frames=10)` wrote animation.html (overwriting the
    run's page) before the GIF refused its frames. Oracle: the refusal names `gif_frames` (or
    `gif_size`), the argument the caller wrote, and the folder is left byte for byte as it was."""
    ball = SceneMesh("head", sphere(0.05), (0.9, 0.9, 0.9, 1.0), 0)
    scene = AnimationScene(
        t=np.linspace(0.0, 1.0, 3), meshes=(ball,), track_names=("head",),
        poses=np.tile(np.eye(4), (3, 1, 1, 1)), contact_point=np.zeros((3, 3)), force=np.zeros((3, 3)),
        in_contact=np.zeros(3, bool), normal_force=np.zeros(3),
    )  # fmt: skip
    assert write_animation(scene, tmp_path / "ok", gif=False).html.is_file()  # the page alone is fine
    page = tmp_path / "animation.html"
    page.write_text("the page of an earlier call")
    for kwargs, name in (({"gif_frames": 10}, "`gif_frames`"), ({"gif_size": (0, 10)}, "`gif_size`")):
        with pytest.raises(ParameterError, match=name):
            write_animation(scene, tmp_path, **kwargs)
        with pytest.raises(ParameterError, match=name):
            write_animation(scene, tmp_path / "new", **kwargs)
        with pytest.raises(ParameterError, match=name):
            write_animation(tmp_path, **kwargs)  # a folder: refused before it is read
    assert sorted(p.name for p in tmp_path.iterdir()) == ["animation.html", "ok"]
    assert page.read_text() == "the page of an earlier call"


def test_cli_animate_refuses_few_gif_frames_before_writing(tmp_path, capsys):
    """Audit finding: `phmassage animate RUN --gif-frames 10` exited 2 with "`n_frames` must be at
    least 50" after writing animation.html. Oracle: exit 2 (bad input), the message names the
    flag `--gif-frames`, nothing is written into --out or the run folder."""
    out = tmp_path / "out"
    assert main(["animate", str(tmp_path), "--out", str(out), "--gif-frames", "10"]) == 2
    err = capsys.readouterr().err
    assert "`--gif-frames` must be an integer of at least 50; got 10" in err and "n_frames" not in err
    assert not out.exists() and not list(tmp_path.iterdir())


# ---------------------------------------------------------------- Python API, notebooks, CLI
@pytest.mark.slow
def test_python_api_from_folder_and_from_pair(default_run, loaded, tmp_path):
    """`write_animation(folder)` writes into the folder; the pair form writes where told; both
    pages describe the same frames."""
    folder, _ = default_run
    again = write_animation(folder, gif=False)
    assert again.html == folder / "animation.html" and again.gif is None
    other = write_animation(tuple(loaded), out=tmp_path / "x", gif=False, max_frames=50)
    assert other.html.parent == tmp_path / "x" and 40 < other.scene.n_frames <= 50
    assert (
        _payload(animation_html(folder))["t"] == _payload(folder.joinpath("animation.html").read_text())["t"]
    )


@pytest.mark.slow
def test_show_animation_is_an_inline_iframe(loaded):
    pytest.importorskip("IPython")
    shown = show_animation(tuple(loaded), max_frames=20)
    assert shown.data.startswith("<div><iframe srcdoc=") and "http" not in html.unescape(shown.data)


@pytest.mark.slow
def test_cli_animate_writes_the_files(default_run, tmp_path, capsys):
    folder, _ = default_run
    out = tmp_path / "anim"
    assert main(["animate", str(folder), "--out", str(out), "--no-gif", "--max-frames", "60"]) == 0
    assert (out / "animation.html").is_file() and not (out / "animation.gif").exists()
    assert "animation.html" in capsys.readouterr().out
    assert _payload((out / "animation.html").read_text())["stride"] > 1


def test_cli_animate_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    """Oracle: the exit codes of phmassage.cli: 4 for a file that cannot be read or is not what it
    should be (a folder without result.npz, a folder that does not exist)."""
    assert main(["animate", str(tmp_path)]) == 4
    assert main(["animate", str(tmp_path / "missing")]) == 4
    err = capsys.readouterr().err
    assert "`result_dir`" in err and "no such folder" in err


def test_cli_animate_exits_4_for_a_malformed_report(tmp_path, capsys):
    """Oracle: the exit codes of phmassage.cli (docs): 4 for a file that is not what it should be,
    here a report.json whose `run` record lacks its fields, or that is not JSON (before: exit 2,
    a ParameterError, and exit 1, an internal error, for the bad JSON)."""
    (tmp_path / "result.npz").write_bytes(b"")  # never read: the record is read first
    (tmp_path / "report.json").write_text(json.dumps({"run": {"task": "pressing"}}))
    assert main(["animate", str(tmp_path)]) == 4
    assert "the key `run` is malformed" in capsys.readouterr().err
    (tmp_path / "report.json").write_text("{not json")
    assert main(["animate", str(tmp_path)]) == 4
    assert "is not a phmassage report: not JSON" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_run_animates_only_when_asked(tmp_path):
    """`phmassage run` is unchanged (no animation); `--animate` adds the page and the GIF."""
    plain, animated = tmp_path / "plain", tmp_path / "animated"
    assert main(["run", "--duration", "0.6", "--no-plots", "--out", str(plain)]) == 0
    assert not list(plain.glob("animation.*"))
    assert main(["run", "--duration", "0.6", "--no-plots", "--animate", "--out", str(animated)]) == 0
    assert (animated / "animation.html").is_file() and (animated / "animation.gif").is_file()


def test_a_rolling_run_is_animated_with_its_ball_as_the_head(tmp_path):
    """Oracle: the ball head (BallContactInterface) is the run's contact interface; the scene draws
    it as the head sphere of the ball's radius (``head.radius``), and the run's data are written."""
    folder = tmp_path / "rolling"
    analysis = run_task("rolling", duration=0.1, plots=False, animate=True, out=folder, save_dt=0.005)
    assert (folder / "animation.html").is_file() and (folder / "animation.gif").is_file()
    scenario, result = load_run(folder)
    scene = build_scene(scenario, result, analysis=analysis)
    head = next(m for m in scene.meshes if m.name == "head")
    radius = scenario.config["head"].radius
    assert_close(np.max(np.linalg.norm(head.mesh.vertices, axis=1)), radius, rtol=1e-12)


def test_a_network_the_animation_cannot_draw_is_refused_before_the_simulation(tmp_path, monkeypatch):
    """Oracle: run_task's contract: an animation that cannot be drawn is refused (ParameterError)
    before simulating, so nothing is lost; an animation that fails after the simulation leaves the
    run's data written and says so."""
    import phmassage.animation as animation
    import phmassage.animation.scene as scene_module
    import phmassage.tasks.run as run_module

    def no_arm(network):
        raise ParameterError("the run's network must hold exactly one FlexibleJointArm to animate")

    simulated = []
    monkeypatch.setattr(scene_module, "animated_components", no_arm)
    real = run_module.simulate_scenario
    monkeypatch.setattr(run_module, "simulate_scenario", lambda *a, **k: simulated.append(1) or real(*a, **k))
    with pytest.raises(ParameterError, match="to animate"):
        run_task(duration=0.1, plots=False, animate=True, out=tmp_path / "a", save_dt=0.005)
    assert simulated == [] and not (tmp_path / "a").exists()
    monkeypatch.undo()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(animation, "write_animation", broken)
    with pytest.raises(ResourceError, match="the run is written into .*could not be: disk full"):
        run_task(duration=0.1, plots=False, animate=True, out=tmp_path / "b", save_dt=0.005)
    assert (tmp_path / "b" / "result.npz").is_file() and (tmp_path / "b" / "report.json").is_file()
