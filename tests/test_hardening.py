"""Bad input and faults as a hostile user would bring them, on copies of a finished run:
each is refused with its exit code and one line naming the file or key, the field and
what was expected, and nothing the earlier stages made is lost; nothing moves the arm
unless every safety input is meaningful."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from photoagent.artifacts import IntentArtifact, ReflectArtifact
from photoagent.config import load_config
from photoagent.errors import LMMError
from photoagent.geometry import look_at
from photoagent.rundir import load_artifact
from photoagent.world.gaussians import write_points_ply
from stages.cli import app
from stages.registry import get_stage, run_stage
from tests.chat_server import ChatServer, completion
from tests.conftest import EXACT, ORACLE, TINY_WORLD

TEDDY = "Give the teddy bear a close-up shot."
runner = CliRunner()


@pytest.fixture(scope="module")
def finished(scenes, tmp_path_factory) -> Path:
    """teddy_lab through execute, once for this module."""
    run = tmp_path_factory.mktemp("hardening") / "teddy"
    shutil.copytree(scenes["teddy_lab"], run)
    config = load_config(cli_overrides=[f"parse-intent.instruction={json.dumps(TEDDY)}"])
    for stage in ("parse-intent", "solve", "reflect", "execute"):
        run_stage(get_stage(stage), run, config)
    return run


@pytest.fixture
def run(finished, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def cli(*args: object):
    return runner.invoke(app, [str(a) for a in args])


def edit_json(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def snapshot(run: Path, folder: str) -> dict[str, bytes]:
    return {str(p): p.read_bytes() for p in sorted((run / folder).rglob("*")) if p.is_file()}


def refused(result, code: int, *words: str) -> None:
    assert result.exit_code == code, result.output
    line = " ".join(result.output.split())
    for word in words:
        assert word in line, line


# ---------------------------------------------------------------- intent values


@pytest.mark.parametrize(("g", "field", "value"), [
    ({"u": 5, "v": -3}, "g.u", "5"),
    ({"theta_deg": 1e9, "phi_deg": 200}, "g.theta_deg", "1000000000.0"),
    ({"phi_deg": 200}, "g.phi_deg", "200"),
    ({"s": float("nan")}, "g.s", "nan"),
])
def test_constraints_out_of_range_stop_solve_reflect_and_execute(run, g, field, value):
    edit_json(run / IntentArtifact.FILE, lambda d: d["g"].update(g))
    executed = snapshot(run, "execute")
    for stage in ("solve", "reflect", "execute"):
        refused(cli(stage, run), 2, "intent.json", f"field '{field}'", value, "expected")
    assert snapshot(run, "execute") == executed


def test_an_anchor_that_names_no_detection_is_an_error(run):
    edit_json(run / IntentArtifact.FILE, lambda d: d.update(anchor="unicorn_1"))
    refused(cli("solve", run), 2, "intent.json", "field 'anchor'", "'unicorn_1'",
            "teddy_bear_1")


# ---------------------------------------------------------------- safety inputs


def test_a_collision_model_without_points_or_with_nan_refuses_before_anything_moves(run):
    from photoagent.robots.safety import Refused, SceneClearance

    T_flange_cam = np.eye(4)
    with pytest.raises(Refused, match="points.ply: the clearance check has no points"):
        SceneClearance(np.zeros((0, 3)), T_flange_cam, "points.ply")
    cloud = np.random.default_rng(0).normal(size=(50, 3))
    cloud[7, 1] = np.nan
    with pytest.raises(Refused, match="1 of 50 points are not finite"):
        SceneClearance(cloud, T_flange_cam, "points.ply")


def test_an_empty_points_ply_on_disk_is_caught_before_execute_moves(run):
    write_points_ply(run / "reconstruct/points.ply", np.zeros((0, 3)), np.zeros((0, 3)))
    executed = snapshot(run, "execute")
    refused(cli("execute", run, "--force"), 2, "points.ply", "corrupt", "reconstruct")
    assert snapshot(run, "execute") == executed


def test_a_target_pose_that_is_not_finite_rigid_and_known_is_refused(run):
    from photoagent.artifacts import CaptureArtifact
    from photoagent.robots import open_robot
    from photoagent.robots.safety import Limits, Refused, SceneClearance, check_motion
    from photoagent.views import sim_arm_start

    config = load_config()
    capture = load_artifact(run, CaptureArtifact)
    good = look_at(np.array([0.6, 0.0, 1.0]), np.array([0.0, 0.0, 0.8]))
    scaled = good.copy()
    scaled[:3, :3] *= 2
    nan = good.copy()
    nan[0, 3] = np.nan
    with open_robot("sim", config, sim_arm_start(capture, run),
                    run / "reconstruct/points.ply") as robot:
        before = robot.joints()
        limits = Limits.from_config(config["execute"]["safety"])
        clearance = SceneClearance(np.array([[5.0, 5.0, 5.0]]), robot.T_flange_cam, "test")
        far = good.copy()
        far[0, 3] = 1e308
        for bad, why in ((nan, "finite"), (scaled, "rigid"), (far, "pose within 1000 m")):
            with pytest.raises(Refused, match=f"target camera pose: expected a {why}"):
                check_motion(robot, bad, limits, clearance)
        # A collision model with no point near the camera says nothing about its path.
        km_away = SceneClearance(np.full((1000, 3), 1e6), robot.T_flange_cam, "points.ply")
        with pytest.raises(Refused, match="knows nothing of the space there") as unknown:
            check_motion(robot, good, limits, km_away)
        assert unknown.value.check == "clearance" and unknown.value.exit_code == 7
        assert np.array_equal(robot.joints(), before)


def test_nan_in_the_reflected_pose_is_an_error_naming_the_field(run):
    edit_json(run / "reflect/reflect.json", lambda d: d["T_star"][0].__setitem__(3, float("nan")))
    refused(cli("execute", run, "--force"), 2, "reflect.json", "T_star")


# ---------------------------------------------------------------- outputs


def test_a_truncated_world_model_is_corrupt_in_status_and_remade(run):
    ply = run / "reconstruct/gaussians.ply"
    ply.write_bytes(ply.read_bytes()[: ply.stat().st_size // 2])
    status = cli("status", run)
    assert status.exit_code == 0 and "corrupt" in status.output, status.output
    overrides = [arg for o in TINY_WORLD for arg in ("-o", o)]
    remade = cli("reconstruct", run, *overrides)
    refused(remade, 0, "rerunning", "gaussians.ply: corrupt", "reconstruct done")
    assert "corrupt" not in cli("status", run, *overrides).output


# ---------------------------------------------------------------- config values


@pytest.mark.parametrize(("stage", "override", "key", "expected"), [
    ("execute", "execute.safety.max_step_m=0", "execute.safety.max_step_m", "greater than 0"),
    ("reflect", "reflect.K=-1", "reflect.K", "greater than or equal to 0"),
    ("reflect", "reflect.delta_theta_deg=.nan", "reflect.delta_theta_deg", "finite number"),
    ("reconstruct", "reconstruct.max_side=0", "reconstruct.max_side", "greater than or equal"),
    ("detect", "detect.backend=magic", "detect.backend", "'geometric'"),
    ("execute", "execute.safety.workspace_min=[1,2]", "execute.safety.workspace_min",
     "is [1, 2]: expected at least 3 items"),
])
def test_a_bad_config_value_is_refused_naming_the_key(run, stage, override, key, expected):
    before = snapshot(run, stage)
    refused(cli(stage, run, "-o", override, "--force"), 2, f"-o '{override}'",
            f"config key '{key}'", expected)
    assert snapshot(run, stage) == before


def test_a_config_file_with_a_word_for_a_number_names_the_file_and_key(run, tmp_path):
    overlay = tmp_path / "fast.yaml"
    overlay.write_text("reflect:\n  K: three\n")
    refused(cli("reflect", run, "--config", overlay), 2, str(overlay), "config key 'reflect.K'",
            "'three'", "integer")


@pytest.mark.parametrize(("override", "key", "bound"), [
    ("capture.views=1000000000", "capture.views", "64"),
    ("reflect.K=1000000", "reflect.K", "100"),
    ("reconstruct.max_gaussians=10000000000", "reconstruct.max_gaussians", "5000000"),
])
def test_a_count_beyond_what_the_machine_holds_is_refused(run, override, key, bound):
    refused(cli("status", run, "-o", override), 2, f"config key '{key}'",
            f"less than or equal to {bound}")


def test_a_yaml_alias_bomb_is_refused_in_a_short_line(run, tmp_path):
    bomb = tmp_path / "bomb.yaml"
    rows = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    rows += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    bomb.write_text("\n".join(rows) + "\nrun:\n  instruction: *a9\n")
    result = cli("status", run, "--config", bomb)
    refused(result, 2, str(bomb), "aliases")
    assert len(result.output) < 1000


@pytest.mark.parametrize("what", ["a directory", "binary"])
def test_a_config_file_that_is_not_yaml_text_names_the_file(run, tmp_path, what):
    overlay = tmp_path / "overlay.yaml"
    if what == "a directory":
        overlay.mkdir()
    else:
        overlay.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    refused(cli("reflect", run, "--config", overlay), 2, str(overlay),
            "is a directory" if what == "a directory" else "not UTF-8")


def test_an_artifact_that_is_a_directory_names_the_path_and_loses_nothing(run):
    reflect_json = run / "reflect/reflect.json"
    kept = reflect_json.read_bytes()
    reflect_json.unlink()
    reflect_json.mkdir()
    before = snapshot(run, "execute")
    refused(cli("execute", run, "--force"), 2, str(reflect_json), "is a directory")
    assert snapshot(run, "execute") == before
    reflect_json.rmdir()
    reflect_json.write_bytes(kept)


# ---------------------------------------------------------------- the command line


def test_an_empty_instruction_is_an_error(run, tmp_path):
    for args in (("parse-intent", run), ("run", tmp_path / "new"), ("init", tmp_path / "new")):
        refused(cli(*args, "--instruction", "  "), 2, "--instruction: empty")
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("text", ["!!!", ": {", "..."])
def test_an_instruction_of_no_word_is_refused_not_read_as_the_default_shot(run, text):
    """As --instruction at once, and from the config when parse-intent reads it."""
    before = snapshot(run, "parse-intent")
    refused(cli("parse-intent", run, "--instruction", text), 2,
            "--instruction: empty, or no word in it")
    refused(cli("parse-intent", run, "-o", f"parse-intent.instruction={json.dumps(text)}"), 2,
            "holds no word")
    assert snapshot(run, "parse-intent") == before


def test_characters_the_planner_cannot_read_are_listed_as_unknown(run):
    text = "Give the teddy bear a close\u2011up shot \U0001F4F8 \u5168\u8eab"
    refused(cli("parse-intent", run, "--instruction", text), 0, "parse-intent done")
    intent = load_artifact(run, IntentArtifact)
    assert "\U0001F4F8" in intent.unknown_words and "\u5168\u8eab" in intent.unknown_words
    assert intent.g.s > 1  # the non-breaking hyphen still reads as close-up


def test_a_run_directory_that_does_not_exist_is_not_invented(tmp_path):
    typo = tmp_path / "rnus" / "run01"
    for command in ("capture", "run", "status"):
        refused(cli(command, typo), 2, str(typo), "photoagent init")
    assert not (tmp_path / "rnus").exists()
    assert cli("capture", typo, "--scene", "banana").exit_code == 0
    assert (typo / "capture/capture.json").exists()


def read_only_cli(run: Path, *args: object) -> subprocess.CompletedProcess:
    """The CLI with `run` on a read-only mount (root writes through mode bits), or made
    read-only by its mode bits for anyone else."""
    command = [sys.executable, "-m", "stages.cli", *map(str, args)]
    if os.geteuid() == 0:
        command = ["unshare", "-m", "sh", "-c", 'mount --bind -o ro "$0" "$0" && exec "$@"',
                   str(run), *command]
    else:
        for path in (run, *run.rglob("*")):
            path.chmod(0o555 if path.is_dir() else 0o444)
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


def test_a_read_only_run_directory_still_answers_status_and_up_to_date(run):
    status = read_only_cli(run, "status", run)
    if "unshare" in status.stderr or "mount" in status.stderr:
        pytest.skip(f"no read-only mount here: {status.stderr.strip()}")
    # (the scenes' test config is not the run's: status calls them stale, and answers)
    assert status.returncode == 0 and "execute" in status.stdout, status.stderr
    solve = read_only_cli(run, "solve", run)
    assert solve.returncode == 0 and "up to date" in solve.stdout, solve.stderr
    must_run = read_only_cli(run, "reflect", run, "-o", "reflect.K=1")
    assert must_run.returncode == 2 and "cannot be written" in must_run.stderr, must_run.stderr
    for path in (run, *run.rglob("*")):
        path.chmod(0o755 if path.is_dir() else 0o644)


def test_a_frame_of_another_size_than_the_intrinsics_is_refused(run):
    import cv2

    from photoagent.rundir import sha256_file

    frame = run / "capture/rgb/0001.png"
    image = cv2.imread(str(frame))
    cv2.imwrite(str(frame), cv2.resize(image, (image.shape[1], image.shape[0] * 3 // 4)))
    # as a capture source that wrote it would have recorded it
    edit_json(run / "capture/capture.json",
              lambda d: d["outputs"].update({"capture/rgb/0001.png": sha256_file(frame)}))
    overrides = [arg for o in TINY_WORLD for arg in ("-o", o)]
    refused(cli("reconstruct", run, *overrides), 2, "0001.png", "640x360 pixels",
            "640x480")


def test_render_refuses_a_pose_with_nan(run, tmp_path):
    pose = tmp_path / "pose.json"
    T = np.eye(4).tolist()
    T[1][3] = float("nan")
    pose.write_text(json.dumps({"T_world_cam": T}))
    out = tmp_path / "view.png"
    refused(cli("render", run, "--pose", pose, "--out", out), 2, "field 'T_world_cam'",
            "finite")
    refused(cli("render", run, "--spherical", "nan,0,30", "--out", out), 2, "RHO > 0")
    assert not out.exists()


def test_an_lmm_refusal_points_at_records_that_exist(run):
    reply = completion(None, refusal="I cannot help with that.")
    with ChatServer([lambda r: reply] * 3) as server:
        config = load_config(cli_overrides=[
            "parse-intent.backend=openai", f"lmm.base_url={server.base_url}",
            "lmm.backoff_s=0.01", f"parse-intent.instruction={json.dumps(TEDDY + ' Now.')}"])
        with pytest.raises(LMMError, match="refused") as refusal:
            run_stage(get_stage("parse-intent"), run, config)
    records = Path(str(refusal.value).split("recorded in ")[1].rstrip(")"))
    assert records.is_dir() and list(records.glob("*.json")), refusal.value
    assert load_artifact(run, IntentArtifact).instruction == TEDDY  # the old intent stays


def test_every_exit_code_is_the_one_the_docs_document():
    """The table of exit codes (docs/pages/design.md) against every PhotoAgentError the
    code raises: each class's code is in the table, and each code in the table but 0 and
    130 is some class's."""
    import importlib
    import pkgutil
    import re

    import photoagent
    from photoagent.errors import PhotoAgentError

    for module in pkgutil.walk_packages(photoagent.__path__, "photoagent."):
        with contextlib.suppress(ImportError):  # an optional driver's package is absent
            importlib.import_module(module.name)
    page = " ".join((Path(__file__).parents[1] / "docs/pages/design.md").read_text().split())
    table = re.search(r"Exit codes: (.*?)\. A stage that fails", page).group(1)
    documented = {int(n) for n in re.findall(r"(?:^|, )(\d+) ", table)}

    def classes(cls: type) -> list[type]:
        return [cls, *(c for sub in cls.__subclasses__() for c in classes(sub))]

    codes = {c.__name__: c.exit_code for c in classes(PhotoAgentError)}
    assert {name: code for name, code in codes.items() if code not in documented} == {}
    assert documented - {0, 130} == set(codes.values())


def test_a_full_disk_is_named_and_the_attempt_does_not_keep_filling_it(tmp_path):
    import errno

    from photoagent.errors import os_error_message
    from photoagent.rundir import staged_folder

    run = tmp_path / "run"
    (run / "reflect").mkdir(parents=True)
    (run / "reflect/reflect.json").write_text("{}")
    with pytest.raises(OSError) as full:
        with staged_folder(run, "reflect") as out:
            (out / "candidates.png").write_bytes(b"\0" * 4096)
            raise OSError(errno.ENOSPC, "No space left on device", str(out / "sheet.png"))
    message = os_error_message(full.value)
    assert "sheet.png: no space left on the device" in message and "removed" in message
    assert not (run / ".reflect.failed").exists() and not (run / ".reflect.partial").exists()
    assert (run / "reflect/reflect.json").read_text() == "{}"  # the earlier output stays


@pytest.fixture
def critic_changed(monkeypatch, tmp_path):
    """photoagent/reasoning/critic.py with one line more, as the code digest reads it (a
    copy: the real file stays as it is for the tests running beside this one)."""
    from photoagent import code_digest

    files = dict(code_digest.module_files())
    changed = tmp_path / "critic.py"
    changed.write_text(files["photoagent.reasoning.critic"].read_text() + "# one line more\n")
    files["photoagent.reasoning.critic"] = changed
    caches = (code_digest.module_files, code_digest.imported_by, code_digest.code_digest)
    for cached in caches:
        cached.cache_clear()
    monkeypatch.setattr(code_digest, "module_files", lambda: files)
    yield
    for cached in caches:
        cached.cache_clear()


def test_a_changed_line_of_the_critic_makes_reflect_and_execute_stale(run, critic_changed):
    from photoagent.code_digest import closure
    from stages.registry import CodeChanged, out_of_date

    made_with = load_config(cli_overrides=TINY_WORLD + EXACT + ORACLE)  # the scenes fixture's
    for stage in ("capture", "reconstruct", "detect"):
        assert "photoagent.reasoning.critic" not in closure(f"stages.{stage}")
        assert out_of_date(get_stage(stage), run, made_with) is None, stage
    instruction = f"parse-intent.instruction={json.dumps(TEDDY)}"  # as `finished` ran it
    config = load_config(cli_overrides=[instruction])
    assert isinstance(out_of_date(get_stage("reflect"), run, config), CodeChanged)
    states = {}
    for row in cli("status", run, "-o", instruction).output.splitlines():
        words = row.replace("\u2502", " ").split()
        if len(words) >= 3 and words[0] in ("reflect", "execute"):
            states[words[0]] = " ".join(words[1:3])
    assert states == {"reflect": "stale (code)", "execute": "stale (upstream)"}
    before = snapshot(run, "reflect")
    assert not run_stage(get_stage("reflect"), run, config, check_code=False)  # kept
    assert snapshot(run, "reflect") == before
    heard = []
    assert run_stage(get_stage("reflect"), run, config, on_rerun=heard.append)
    assert "made by other code" in heard[0]
    assert load_artifact(run, ReflectArtifact).code != json.loads(
        before[str(run / "reflect/reflect.json")])["code"]


def test_report_names_a_photo_that_execute_took_and_is_gone(run):
    (run / "execute/photo.png").unlink()
    refused(cli("report", run), 2, str(run / "execute/photo.png"), "missing", "execute")
    assert (run / "report.html").exists()  # the report of what is there is still written


def test_only_a_file_systems_errors_are_called_the_users_input():
    import errno

    from photoagent.errors import os_error_message

    assert os_error_message(IsADirectoryError(errno.EISDIR, "Is a directory", "run.yaml")) == (
        "run.yaml: is a directory, expected a file")
    assert os_error_message(OSError(errno.ENOSPC, "No space left on device")) == (
        "a file: no space left on the device")  # a write that names no file
    assert os_error_message(ConnectionRefusedError(errno.ECONNREFUSED, "refused")) is None
