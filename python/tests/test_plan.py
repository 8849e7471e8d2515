"""plan_images: the command line's `run` as one call, and the Plan it returns.

The tests named test_data_* need the shared data folder (DOWNLINK_DATA, holding ai4mars/) and
the `downlink` binary; they are skipped, saying so, when either is absent."""

import pickle
import subprocess

import numpy as np
import pytest
from conftest import data_folder, png

import downlink


def synthetic_folder(folder, n=8, seed=3):
    """`n` 64 x 64 PNGs: smooth ramps and noisy textures in alternating stretches."""
    rng = np.random.default_rng(seed)
    folder.mkdir()
    y, x = np.mgrid[0:64, 0:64]
    for i in range(n):
        if (i // 3) % 2 == 0:
            img = (x * 2 + y + rng.integers(0, 8, size=(64, 64))) % 256
        else:
            img = rng.integers(0, 256, size=(64, 64))
        png(folder / f"img{i:02d}.png", img)
    return folder


@pytest.fixture
def folder(tmp_path):
    return synthetic_folder(tmp_path / "images")


def test_a_folder_is_planned_in_file_name_order(folder, tmp_path):
    plan = downlink.plan_images(folder, 3)
    assert isinstance(plan, downlink.Plan) and len(plan) == 8
    assert plan.files == sorted(p.name for p in folder.iterdir())
    sel = plan.selected
    assert sel.dtype == np.int64 and len(sel) == 3 and sel.tolist() == sorted(sel.tolist())
    assert plan.selected_files == [plan.files[i] for i in sel]
    assert sorted(plan.send_order.tolist()) == sel.tolist()
    assert len(plan.send_reasons) == 3
    assert plan.state_names == ["bedrock", "sand", "soil"]
    assert plan.posterior.shape == (8, 3) and plan.class_probabilities.shape == (8, 3)
    np.testing.assert_allclose(plan.posterior.sum(axis=1), 1.0, atol=1e-9)
    before, after = plan.entropy_before_bits, plan.entropy_after_bits
    assert before.shape == after.shape == (8,)
    assert abs(before.sum() - plan.prior_residual_entropy_bits) < 1e-9
    assert abs(after.sum() - plan.expected_residual_entropy_bits) < 1e-9
    assert np.all(after[sel] == 0.0)
    assert list(plan.comparison) == ["optimal", "periodic", "random"]
    assert plan.comparison["optimal"] == plan.expected_residual_entropy_bits
    assert plan.skipped_images == [] and plan.classification_accuracy is None
    # The built-in pair is named as the command line names it.
    inputs = dict(plan.inputs)
    assert inputs["classifier"] == inputs["model"] and "built in" in inputs["classifier"]
    assert inputs["images"] == str(folder)
    # What plan_images decides, select decides from the same evidence.
    hmm = downlink.default_model()
    clf = downlink.TextureClassifier.default()
    _, probs = clf.classify(sorted(folder.iterdir()))
    lik = downlink.soft_evidence(probs, clf.class_frequencies)
    again = downlink.select(hmm, lik=lik, budget=3)
    assert again.selected.tolist() == sel.tolist()
    assert abs(again.expected_residual_entropy_bits - plan.expected_residual_entropy_bits) < 1e-12


def test_plans_pickle_and_read_back_from_json(folder, tmp_path):
    plan = downlink.plan_images(folder, 2, thumbnail=16)
    assert pickle.loads(pickle.dumps(plan)) == plan
    assert downlink.Plan.from_json(plan.to_json()) == plan
    out = tmp_path / "out"
    plan.write(out)
    assert sorted(p.name for p in out.iterdir()) == ["plan.csv", "plan.json", "report.html"]
    assert (out / "plan.json").read_text() == plan.to_json()
    assert (out / "plan.csv").read_text() == plan.to_csv()
    assert (out / "report.html").read_text() == plan.render_report()
    assert plan.render_report().startswith("<!DOCTYPE html>")
    other = downlink.plan_images(folder, 3, thumbnail=16)
    assert other != plan and plan != "a plan"
    with pytest.raises(downlink.DownlinkError, match="plan.json"):
        downlink.Plan.from_json(plan.to_json().replace('"downlink-plan/1"', '"other/9"'))


def test_plan_images_takes_objects_files_and_the_run_options(folder, tmp_path):
    base = downlink.plan_images(folder, 3, thumbnail=0)
    clf, hmm = downlink.TextureClassifier.default(), downlink.default_model()
    given = downlink.plan_images(folder, 3, classifier=clf, model=hmm, thumbnail=0)
    assert given.selected.tolist() == base.selected.tolist()
    assert dict(given.inputs)["classifier"] == "a downlink.TextureClassifier"
    path = tmp_path / "model.toml"
    hmm.save(path)
    by_file = downlink.plan_images(folder, 3, model=path, thumbnail=0)
    assert dict(by_file.inputs)["model"] == str(path)
    assert by_file.posterior.tolist() == base.posterior.tolist()
    hard = downlink.plan_images(folder, 3, evidence="hard", method="greedy",
                                baselines=["uncertainty"], thumbnail=0)
    assert hard.method == "greedy" and list(hard.comparison) == ["greedy", "uncertainty"]
    assert dict(hard.inputs)["evidence"] == "hard"
    kept = downlink.plan_images(folder, 3, must=[0], must_not=[1], thumbnail=0)
    assert 0 in kept.selected.tolist() and 1 not in kept.selected.tolist()
    adapted = downlink.plan_images(folder, 3, adapt_transitions=True, prior_strength=5.0,
                                   thumbnail=0)
    assert "prior strength 5" in dict(adapted.inputs)["transitions"]
    manifest = tmp_path / "m.csv"
    files = sorted(p.name for p in folder.iterdir())
    rows = [f"{f},{100 + 50 * i}" for i, f in enumerate(files)]
    manifest.write_text("file,cost\n" + "\n".join(rows) + "\n")
    cost = downlink.plan_images(folder, cost_budget=400, manifest=manifest, thumbnail=0)
    assert cost.budget_unit == "cost" and cost.budget == 400
    assert sum(100 + 50 * i for i in cost.selected) <= 400


def test_bad_images_are_an_error_or_skipped(folder):
    (folder / "img99.png").write_bytes(b"not a png")
    with pytest.raises(downlink.DownlinkError, match="img99.png"):
        downlink.plan_images(folder, 2)
    plan = downlink.plan_images(folder, 2, skip_bad_images=True)
    assert len(plan) == 8 and [f for f, _ in plan.skipped_images] == ["img99.png"]


def test_plan_images_refuses_what_run_refuses(folder, tmp_path):
    with pytest.raises(downlink.DownlinkError, match="no budget"):
        downlink.plan_images(folder)
    with pytest.raises(downlink.DownlinkError, match="not both"):
        downlink.plan_images(folder, 2, 100)
    with pytest.raises(downlink.DownlinkError, match="manifest"):
        downlink.plan_images(folder, 2, segment_column="site")
    with pytest.raises(downlink.DownlinkError, match="used with map"):
        downlink.plan_images(folder, 2, position_sigma=5.0)
    with pytest.raises(downlink.DownlinkError, match="evidence"):
        downlink.plan_images(folder, 2, evidence="fuzzy")
    with pytest.raises(downlink.DownlinkError, match="cost"):
        downlink.plan_images(folder, cost_budget=10)
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(downlink.DownlinkError, match="not a folder"):
        downlink.plan_images(folder, 2, out=afile)
    for name in ["method", "seed", "must", "thumbnail", "map_trust", "adapt_transitions"]:
        with pytest.raises(downlink.DownlinkError, match=name):
            downlink.plan_images(folder, 2, **{name: None})
    with pytest.raises(TypeError):
        downlink.plan_images(folder, 2, 3, None)  # manifest is keyword-only




def test_data_plan_images_equals_run(cli, tmp_path):
    """The first 80 AI4Mars Navcam images of the manifest (file order): plan_images writes
    plan.json, plan.csv and report.html byte for byte as `downlink run` does, with the same
    selection."""
    data = data_folder()
    lines = (data / "manifest.csv").read_text().splitlines()
    manifest = tmp_path / "first80.csv"
    manifest.write_text("\n".join(lines[:81]) + "\n")
    images = data / "images"
    run_out, py_out = tmp_path / "run", tmp_path / "py"
    subprocess.run([cli, "run", "--images", str(images), "--manifest", str(manifest),
                    "--budget", "10", "--out", str(run_out)], check=True, capture_output=True)
    plan = downlink.plan_images(images, 10, manifest=manifest, out=py_out)
    written = (run_out / "plan.json").read_text()
    assert plan.selected.tolist() == downlink.Plan.from_json(written).selected.tolist()
    assert len(plan) == 80 and len(plan.selected) == 10
    assert plan.to_json() == written
    for name in ["plan.json", "plan.csv", "report.html"]:
        assert (py_out / name).read_bytes() == (run_out / name).read_bytes(), name


def test_the_defaults_shown_are_the_defaults_used(folder):
    """Writing out every default plan_images's signature shows changes nothing; they are the
    command line's `run` defaults (cost column `cost`, prior strength 100, thumbnails 96)."""
    import test_stub

    shown = test_stub.stub_defaults(test_stub.STUBS.plan_images)
    assert shown["cost_column"] == "cost" and shown["thumbnail"] == 96
    assert shown["prior_strength"] == 100.0 and shown["baselines"] == ("periodic", "random")
    shown = {k: v for k, v in shown.items() if k not in ("budget",)}
    assert downlink.plan_images(folder, 2).to_json() == downlink.plan_images(
        folder, 2, **shown).to_json()


def run_help_defaults(cli):
    """{flag: default} of `downlink run --help`."""
    text = subprocess.run([cli, "run", "--help"], check=True, capture_output=True,
                          text=True).stdout
    out, flag = {}, None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("--"):
            flag = stripped.split()[0][2:]
        elif stripped.startswith("[default: ") and flag:
            out[flag] = stripped[len("[default: "):-1]
    return out


def test_the_defaults_are_runs(cli):
    """Every default of `downlink run --help` is the default of the keyword of the same name."""
    import test_stub

    shown = test_stub.stub_defaults(test_stub.STUBS.plan_images)
    cli_defaults = run_help_defaults(cli)
    as_python = {"off": False, "on": True}
    checked = []
    for flag, value in cli_defaults.items():
        name = flag.replace("-", "_")
        if name not in shown:
            continue  # the map's reading options belong to UnitMap.load
        ours = shown[name]
        if isinstance(ours, tuple):
            assert ",".join(ours) == value, flag
        elif isinstance(ours, bool):
            assert as_python[value] is ours, flag
        else:
            assert type(ours)(value) == ours, flag
        checked.append(name)
    assert {"cost_column", "thumbnail", "prior_strength", "baselines", "method", "seed",
            "evidence", "label_column", "map_trust", "adapt_transitions"} <= set(checked)


def test_plan_images_equals_run_with_a_map(cli, folder, tmp_path):
    """On a synthetic traverse with a unit map and positions in the manifest, plan_images and
    `downlink run --map` write the same three files, byte for byte."""
    files = sorted(p.name for p in folder.iterdir())
    manifest = tmp_path / "m.csv"
    rows = [f"{f},{10.0 * i},5.0,{'soil' if i < 4 else 'sand'}" for i, f in enumerate(files)]
    manifest.write_text("file,x,y,label\n" + "\n".join(rows) + "\n")
    units = [("soil", -5, 35), ("sand", 35, 80)]
    features = ",".join(
        '{"type": "Feature", "properties": {"unit": "%s"}, "geometry": {"type": "Polygon", '
        '"coordinates": [[[%d, -10], [%d, -10], [%d, 20], [%d, 20], [%d, -10]]]}}'
        % (u, a, b, b, a, a) for u, a, b in units)
    geojson = tmp_path / "units.geojson"
    geojson.write_text('{"type": "FeatureCollection", "features": [%s]}' % features)
    run_out, py_out = tmp_path / "run", tmp_path / "py"
    subprocess.run([cli, "run", "--images", str(folder), "--manifest", str(manifest),
                    "--budget", "3", "--map", str(geojson), "--position-sigma", "2",
                    "--map-trust", "0.5", "--out", str(run_out)], check=True,
                   capture_output=True)
    plan = downlink.plan_images(folder, 3, manifest=manifest, map=downlink.UnitMap.load(geojson),
                                position_sigma=2.0, map_trust=0.5, out=py_out)
    assert "map" in dict(plan.inputs) and plan.classification_accuracy is not None
    for name in ["plan.json", "plan.csv", "report.html"]:
        assert (py_out / name).read_bytes() == (run_out / name).read_bytes(), name
    with pytest.raises(downlink.DownlinkError, match="position_sigma"):
        downlink.plan_images(folder, 3, manifest=manifest, map=downlink.UnitMap.load(geojson))


def test_data_novelty_budget_returns_the_most_novel_images(tmp_path):
    """With the shipped classifier (which has a novelty model), every image has a novelty
    percentile; a novelty budget of 2 returns the two most novel images of the traverse (the
    first pick is the highest score, so the highest percentile), marked novel, with the rest of
    the budget chosen by the information objective; without a budget nothing is novel."""
    folder = data_folder()
    rows = (folder / "manifest.csv").read_text().splitlines()
    manifest = tmp_path / "m.csv"
    manifest.write_text("\n".join(rows[:41]) + "\n")
    plain = downlink.plan_images(folder / "images", 6, manifest=manifest)
    novel = downlink.plan_images(folder / "images", 6, manifest=manifest, novelty_budget=2)
    assert plain.novelty is not None and len(plain.novelty) == 40
    assert np.all((plain.novelty >= 0) & (plain.novelty <= 100))
    assert len(plain.novel) == 0
    assert len(novel.novel) == 2
    assert set(novel.novel) <= set(novel.selected)
    assert int(np.argmax(novel.novelty)) in set(novel.novel)
    assert len(novel.selected) == 6
    with pytest.raises(downlink.DownlinkError, match="novelty-budget"):
        downlink.plan_images(folder / "images", 6, manifest=manifest, novelty_budget=7)
