"""Texture classifiers with descriptor families besides the texton histogram (LBP, grey-level
and co-occurrence statistics), through the Python package.

The package cannot train a texture classifier (there is no training call), so the classifiers
here are trained by the command line (`downlink texture train --descriptors ...`) and loaded,
classified with and planned with from Python. The tests are skipped, saying so, when no
`downlink` binary that knows --descriptors is found ($DOWNLINK_BIN, target/release/downlink,
PATH, then target/debug/downlink)."""

import csv
import json
import pickle
import subprocess

import numpy as np
import pytest
from conftest import ROOT, cli_path, png

import downlink

FORMAT_DESCRIPTORS = "downlink-texture-classifier/2"
# Named as the built-in model's states, so that plan_images can use the built-in model.
CLASSES = ["bedrock", "sand", "soil"]


def texture(kind, rng, h=32, w=40):
    """A 32 x 40 uint8 image of one of three textures: stripes at a random angle and period,
    fine uniform noise, or a coarse checkerboard, all with added noise."""
    y, x = np.mgrid[0:h, 0:w].astype(float)
    if kind == 0:
        a, period = rng.uniform(0, np.pi), rng.uniform(5, 8)
        v = np.sin((x * np.cos(a) + y * np.sin(a)) * 2 * np.pi / period)
    elif kind == 1:
        v = rng.uniform(-1, 1, size=(h, w))
    else:
        sq = int(rng.integers(9, 13))
        v = np.where(((x // sq + y // sq) % 2) == 0, 1.0, -1.0)
    v = v + rng.uniform(-0.3, 0.3, size=(h, w))
    return np.clip(128 + 90 * v, 0, 255).astype(np.uint8)


def image_folder(folder, n, seed):
    """`n` images per class in class folders `folder/<class>/NN.png`; returns the arrays and
    the relative files and classes, in that order."""
    rng = np.random.default_rng(seed)
    arrays, files, labels = [], [], []
    for c, name in enumerate(CLASSES):
        (folder / name).mkdir(parents=True)
        for i in range(n):
            img = texture(c, rng)
            png(folder / name / f"{i:02d}.png", img)
            arrays.append(img)
            files.append(f"{name}/{i:02d}.png")
            labels.append(name)
    return arrays, files, labels


def knows_descriptors(path):
    """Whether the binary at `path` has `texture train --descriptors`."""
    try:
        out = subprocess.run([path, "texture", "train", "--help"], capture_output=True,
                             text=True, timeout=60)
    except OSError:
        return False
    return out.returncode == 0 and "--descriptors" in out.stdout


@pytest.fixture(scope="module")
def descriptor_cli():
    """A `downlink` binary with --descriptors (skipped when there is none)."""
    debug = ROOT / "target" / "debug" / "downlink"
    for path in [cli_path(), str(debug) if debug.is_file() else None]:
        if path and knows_descriptors(path):
            return path
    pytest.skip("no downlink binary with `texture train --descriptors` (build it with cargo "
                "build --release, or set DOWNLINK_BIN)")


def summary_of(doc):
    """The descriptors summary a classifier file implies: `textons (K, NORM)` for the texton
    histogram alone, `SET (K textons, NORM)` for a set with textons, the set otherwise."""
    norm = doc["features"].get("normalisation", "l1")
    if "descriptors" not in doc:
        return f"textons ({doc['features']['kmeans']['k']}, {norm})"
    s = doc["descriptors"]["set"]
    if "textons" in doc:
        return f"{s} ({doc['features']['kmeans']['k']} textons, {norm})"
    return s


def write_manifest(path, files, labels):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["file", "label"])
        w.writerows(zip(files, labels))


@pytest.fixture(scope="module")
def trained(descriptor_cli, tmp_path_factory):
    """A classifier trained by the command line with `--descriptors lbp+grey+glcm` on 8 images
    per class, its --json summary, and fresh test images (folder, arrays, files, labels)."""
    tmp = tmp_path_factory.mktemp("descriptors")
    train_dir = tmp / "train"
    _, files, labels = image_folder(train_dir, 8, seed=1)
    write_manifest(tmp / "train.csv", files, labels)
    clf = tmp / "clf.json"
    out = subprocess.run(
        [descriptor_cli, "texture", "train", "--descriptors", "lbp+grey+glcm", "--crop", "full",
         "--folds", "3", "--min-class-images", "2", "--c-grid", "1,16", "--seed", "4", "--json",
         "--images", str(train_dir), "--manifest", str(tmp / "train.csv"), "--out", str(clf)],
        capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    test_dir = tmp / "test"
    arrays, tfiles, tlabels = image_folder(test_dir, 5, seed=2)
    write_manifest(tmp / "test.csv", tfiles, tlabels)
    return {"cli": descriptor_cli, "tmp": tmp, "clf": clf, "summary": summary,
            "test_dir": test_dir, "arrays": arrays, "files": tfiles, "labels": tlabels}


def test_a_descriptor_classifier_file_loads_and_classifies(trained):
    """A ".../2" classifier file without textons loads (TextureClassifier.load), keeps its
    format and descriptor set through to_json, and classifies fresh images of the three
    clearly separable classes correctly, from paths and from arrays alike (the same labels and
    bit-identical probabilities)."""
    summary = trained["summary"]
    assert summary["descriptors"] == "lbp+grey+glcm" and summary["textons"] == 0, summary
    clf = downlink.TextureClassifier.load(trained["clf"])
    assert clf.classes == CLASSES
    doc = json.loads(clf.to_json())
    assert doc["format"] == FORMAT_DESCRIPTORS
    assert doc["descriptors"]["set"] == "lbp+grey+glcm"
    assert "textons" not in doc
    assert clf.emission.shape == (3, 3)
    assert clf.accuracy == summary["cv_accuracy"]
    paths = [trained["test_dir"] / f for f in trained["files"]]
    labels, probs = clf.classify(paths)
    assert labels == trained["labels"]
    assert probs.shape == (15, 3)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-9)
    assert [CLASSES[i] for i in probs.argmax(axis=1)] == labels
    labels2, probs2 = clf.classify(trained["arrays"])
    assert labels2 == labels
    np.testing.assert_array_equal(probs2, probs)
    streamed = list(clf.classify_iter(iter(paths), batch_size=4))
    assert [lab for lab, _ in streamed] == labels
    np.testing.assert_array_equal(np.stack([p for _, p in streamed]), probs)


def test_python_and_the_command_line_classify_alike(trained):
    """The Python classification of the test images agrees with `downlink texture classify`
    with the same file: the same predicted class per image and the probabilities of
    predictions.csv (6 decimals); the command line's --json names the descriptors."""
    pred = trained["tmp"] / "pred.csv"
    out = subprocess.run(
        [trained["cli"], "texture", "classify", "--json", "--classifier", str(trained["clf"]),
         "--images", str(trained["test_dir"]), "--manifest", str(trained["tmp"] / "test.csv"),
         "--out", str(pred)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["descriptors"] == "lbp+grey+glcm"
    with open(pred, newline="") as f:
        rows = list(csv.DictReader(f))
    clf = downlink.TextureClassifier.load(trained["clf"])
    labels, probs = clf.classify([trained["test_dir"] / r["file"] for r in rows])
    assert labels == [r["predicted"] for r in rows]
    theirs = np.array([[float(r[f"p_{c}"]) for c in CLASSES] for r in rows])
    np.testing.assert_allclose(probs, theirs, atol=5e-7)


def test_json_and_pickle_round_trips_keep_the_descriptors(trained):
    """from_json(to_json()) and pickle give a classifier with the same text and the same
    answers."""
    clf = downlink.TextureClassifier.load(trained["clf"])
    text = clf.to_json()
    back = downlink.TextureClassifier.from_json(text)
    assert back.to_json() == text
    unpickled = pickle.loads(pickle.dumps(clf))
    assert unpickled.to_json() == text
    a, pa = clf.classify(trained["arrays"])
    for other in (back, unpickled):
        b, pb = other.classify(trained["arrays"])
        assert b == a
        np.testing.assert_array_equal(pb, pa)


def test_the_descriptors_property(trained):
    """TextureClassifier.descriptors is the command line's summary: the set alone for a set
    without textons."""
    if not hasattr(downlink.TextureClassifier, "descriptors"):
        pytest.skip("TextureClassifier.descriptors is not in this build of the package")
    clf = downlink.TextureClassifier.load(trained["clf"])
    assert clf.descriptors == "lbp+grey+glcm"
    assert "lbp+grey+glcm" in repr(clf)
    builtin = downlink.TextureClassifier.default()
    assert builtin.descriptors == summary_of(json.loads(builtin.to_json()))


def test_a_plan_with_a_descriptor_classifier_names_its_descriptors(trained):
    """plan_images with the descriptor classifier (as an object or as its file) carries a
    `descriptors` provenance entry naming the set, beside the cross-validated accuracy, and
    classifies the images as the classifier does; with the built-in classifier the entry
    names the built-in one's descriptors."""
    folder = trained["tmp"] / "traverse"
    folder.mkdir()
    order = [0, 1, 5, 6, 10, 11, 2, 7]  # bedrock, bedrock, sand, sand, soil, soil, ...
    for k, i in enumerate(order):
        png(folder / f"img{k:02d}.png", trained["arrays"][i])
    clf = downlink.TextureClassifier.load(trained["clf"])
    expected = [trained["labels"][i] for i in order]
    for given in (clf, trained["clf"]):
        plan = downlink.plan_images(folder, 3, classifier=given, thumbnail=0)
        inputs = dict(plan.inputs)
        assert inputs["descriptors"] == "lbp+grey+glcm", plan.inputs
        assert inputs["cross-validated accuracy"] == f"{clf.accuracy:.4f}", plan.inputs
        assert plan.state_names == CLASSES
        assert plan.classification == expected
        assert "lbp+grey+glcm" in plan.to_json()  # plan.json keeps the provenance
    assert dict(plan.inputs)["classifier"] == str(trained["clf"])
    builtin = dict(downlink.plan_images(folder, 3, thumbnail=0).inputs)
    doc = json.loads(downlink.TextureClassifier.default().to_json())
    assert builtin["descriptors"] == summary_of(doc), builtin


def test_a_hand_edited_descriptor_classifier_is_refused(trained):
    """from_json refuses a ".../2" text whose standardiser has an sd of 0, or whose format
    says ".../1", with a DownlinkError naming the field."""
    doc = json.loads(downlink.TextureClassifier.load(trained["clf"]).to_json())
    bad = json.loads(json.dumps(doc))
    bad["descriptors"]["standardiser"]["sd"][3] = 0.0
    with pytest.raises(downlink.DownlinkError, match=r"sd\[3\]: expected > 0"):
        downlink.TextureClassifier.from_json(json.dumps(bad))
    bad = dict(doc, format="downlink-texture-classifier/1")
    with pytest.raises(downlink.DownlinkError, match="format: expected"):
        downlink.TextureClassifier.from_json(json.dumps(bad))



def test_train_texture_gives_the_cli_classifier(tmp_path, descriptor_cli):
    """downlink.train_texture is the library call of `texture train`: the same images, labels,
    groups and arguments give the same classifier file as the command line (but for the name of
    the grouping), and its search lists every descriptor set it was given."""
    folder = tmp_path / "imgs"
    _, files, labels = image_folder(folder, 8, seed=4)
    groups = [f"site{i // 4}" for i in range(len(files))]
    images = [folder / f for f in files]
    sets = ["lbp+grey", "grey+glcm"]
    clf = downlink.train_texture(images, labels, groups, descriptors=sets, folds=3, seed=2,
                                 crop="full")
    assert clf.classes == CLASSES
    assert [r["descriptors"] for r in clf.search] == sets
    assert clf.accuracy == max(r["cv_accuracy"] for r in clf.search)
    manifest = tmp_path / "m.csv"
    manifest.write_text("file,label,site\n" + "".join(
        f"{f},{l},{g}\n" for f, l, g in zip(files, labels, groups)))
    out = tmp_path / "cli.json"
    subprocess.run([str(descriptor_cli), "texture", "train", "--images", str(folder),
                    "--manifest", str(manifest), "--segment-column", "site", "--descriptors",
                    ",".join(sets), "--folds", "3", "--seed", "2", "--crop", "full",
                    "--min-class-images", "2",
                    "--out", str(out)], check=True, capture_output=True)
    cli = json.loads(out.read_text())
    mine = json.loads(clf.to_json())
    assert cli["cv"].pop("grouped_by") == "site" and mine["cv"].pop("grouped_by") == "groups"
    assert mine == cli
    with pytest.raises(downlink.DownlinkError, match="preset: expected"):
        downlink.train_texture(images, labels, preset="gabor")
    with pytest.raises(downlink.DownlinkError, match="descriptors: "):
        downlink.train_texture(images, labels, descriptors=["lbp+gabor"])
    with pytest.raises(downlink.DownlinkError, match="labels: expected one per image"):
        downlink.train_texture(images, labels[:-1])
