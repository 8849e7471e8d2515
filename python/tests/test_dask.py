"""downlink.dask: classify_archive and plan_traverses on Dask.

The tests named test_data_* need the shared data folder (DOWNLINK_DATA, holding ai4mars/) and,
for the comparison with the command line, the `downlink` binary; they run on a LocalCluster of
two worker processes and are skipped, saying so, when a resource is absent. The others use
synthetic frames."""

import csv
import inspect
import json
import logging
import pathlib
import subprocess
import types
import warnings

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
dask = pytest.importorskip("dask")
dd = pytest.importorskip("dask.dataframe")
distributed = pytest.importorskip("distributed")

import downlink  # noqa: E402
import downlink.dask as ddl  # noqa: E402
from conftest import ROOT, cli_path, data_folder, likelihoods, png  # noqa: E402

N_IMAGES = 200
STATES = ["bedrock", "sand", "soil"]
PROBS = [f"p_{s}" for s in STATES]
NOVELTY = ["novelty", "novelty_score", "novelty_features"]
COLUMNS = ["path", "predicted"] + PROBS + NOVELTY
NEW = (["selected"] + [f"posterior_{s}" for s in STATES]
       + ["entropy_before_bits", "entropy_after_bits", "expected_residual_entropy_bits"])


# ---------------------------------------------------------------- fixtures



@pytest.fixture(scope="module")
def manifest():
    """The first N_IMAGES rows of the AI4Mars manifest (five sites), with their paths."""
    folder = data_folder()
    rows = pd.read_csv(folder / "manifest.csv", nrows=N_IMAGES)
    rows["path"] = [str(folder / "images" / f) for f in rows["file"]]
    return rows


@pytest.fixture(scope="module")
def client():
    """A Client of a LocalCluster of two single-threaded worker processes."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def classified(manifest, client):
    """classify_archive of the manifest's images, 4 partitions, on the cluster."""
    return ddl.classify_archive(list(manifest["path"]), blocksize=50).compute()


def synthetic(seed=3, sizes=(7, 5, 9), states=STATES):
    """A classified archive of three traverses in shuffled row order, with costs."""
    rng = np.random.default_rng(seed)
    rows = []
    for name, size in zip("abc", sizes):
        for t in range(size):
            p = rng.dirichlet(np.full(len(states), 0.6))
            rows.append({"traverse": name, "sclk": 1000 * t + int(rng.integers(0, 999)),
                         "path": f"{name}/{t}.png", "predicted": states[int(np.argmax(p))],
                         **{f"p_{s}": v for s, v in zip(states, p)},
                         "cost": int(rng.integers(1, 4))})
    frame = pd.DataFrame(rows)
    return frame.iloc[rng.permutation(len(frame))].reset_index(drop=True)


def in_order(frame, traverse, by="traverse", order="sclk"):
    return frame[frame[by] == traverse].sort_values(order, kind="mergesort")


# ---------------------------------------------------------------- classify_archive

def rust_exp(x):
    """`x` as Rust's `{:.6e}` writes it (1.234567e-3, no sign or padding of a positive
    exponent)."""
    mantissa, exponent = f"{x:.6e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def test_data_classify_archive_equals_the_cli(manifest, classified, tmp_path):
    """The labels of `downlink texture classify` on the same 200 images, and its probabilities
    as it writes them (six decimals)."""
    cli = cli_path()
    if cli is None:
        pytest.skip("the downlink binary is absent (build it with cargo build --release, or set "
                    "DOWNLINK_BIN)")
    folder = data_folder()
    listing = tmp_path / "manifest.csv"
    manifest[["file"]].to_csv(listing, index=False)
    out = tmp_path / "predictions.csv"
    subprocess.run([cli, "texture", "classify", "--images", str(folder / "images"),
                    "--manifest", str(listing), "--out", str(out)],
                   check=True, capture_output=True)
    with out.open(newline="") as f:
        theirs = list(csv.DictReader(f))
    assert list(classified.columns) == COLUMNS
    assert list(theirs[0]) == ["file"] + COLUMNS[1:]
    assert list(classified.index) == list(range(N_IMAGES))
    assert [pathlib.Path(p).name for p in classified["path"]] == [r["file"] for r in theirs]
    assert list(classified["predicted"]) == [r["predicted"] for r in theirs]
    for column in PROBS:
        ours = [f"{p:.6f}" for p in classified[column]]
        assert ours == [r[column] for r in theirs], column
    assert [f"{p:.2f}" for p in classified["novelty"]] == [r["novelty"] for r in theirs]
    assert [rust_exp(p) for p in classified["novelty_score"]] == [
        r["novelty_score"] for r in theirs]
    assert list(classified["novelty_features"]) == [r["novelty_features"] for r in theirs]
    assert len(set(classified["predicted"])) > 1


def test_data_results_do_not_depend_on_partitions(manifest, classified, client, monkeypatch):
    """1, 2 and 4 partitions (and the local threaded scheduler) give identical frames."""
    paths = list(manifest["path"])
    for blocksize in [N_IMAGES, N_IMAGES // 2]:
        ddf = ddl.classify_archive(paths, blocksize=blocksize)
        assert ddf.npartitions == N_IMAGES // blocksize
        pd.testing.assert_frame_equal(ddf.compute(), classified, check_exact=True)
    # Built without the Client (a collection built under one holds its scattered classifier).
    monkeypatch.setattr(ddl, "_active_client", lambda: None)
    four = ddl.classify_archive(paths[:40], blocksize=10)
    assert four.npartitions == 4 and four.divisions == (0, 10, 20, 30, 39)
    local = four.compute(scheduler="threads")
    pd.testing.assert_frame_equal(local, classified.iloc[:40], check_exact=True)


def _cluster(workers):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                           dashboard_address=None, silence_logs=logging.CRITICAL)
    return cluster, Client(cluster, set_as_default=False)


def test_data_parquet_is_byte_identical_on_one_and_two_workers(manifest, classified, client,
                                                               tmp_path):
    """The same images classified on a cluster of one worker and on one of two give Parquet
    files equal byte for byte."""
    pytest.importorskip("pyarrow")
    paths = list(manifest["path"][:60])
    files = []
    for workers in (1, 2):
        cluster, other = _cluster(workers)
        with cluster, other, other.as_current():
            frame = ddl.classify_archive(paths, blocksize=20).compute()
        files.append(tmp_path / f"workers{workers}.parquet")
        frame.to_parquet(files[-1], engine="pyarrow")
    pd.testing.assert_frame_equal(frame, classified.iloc[:60], check_exact=True)
    assert files[0].read_bytes() == files[1].read_bytes()


def test_data_a_worker_killed_mid_job_changes_nothing(manifest, classified, tmp_path):
    """One of two workers is killed while the images are being classified: Dask recomputes
    its tasks elsewhere and the frame is the complete, identical one."""
    import os
    import time

    cluster, other = _cluster(2)
    with cluster, other, other.as_current():
        ddf = ddl.classify_archive(list(manifest["path"]), blocksize=10)
        future = other.compute(ddf)
        victim = sorted(other.scheduler_info()["workers"])[0]
        deadline = time.monotonic() + 60
        # Wait until the victim holds or runs classification tasks, then kill its process.
        while time.monotonic() < deadline:
            busy = other.processing(workers=[victim]).get(victim, ())
            if any("downlink-classify" in str(k) for k in busy):
                break
            time.sleep(0.05)
        assert not future.done(), "the job ended before a worker could be killed"
        other.run(os._exit, 1, workers=[victim], on_error="ignore")
        frame = future.result(timeout=300)
        assert victim not in other.scheduler_info()["workers"], "the worker was not killed"
    pd.testing.assert_frame_equal(frame, classified, check_exact=True)
    assert len(frame) == N_IMAGES


def test_data_the_classifier_is_shipped_once(manifest, client):
    """With a Client the classifier is scattered to every worker before the computation, and
    every partition's task depends on that one copy."""
    ddf = ddl.classify_archive(list(manifest["path"][:8]), blocksize=2)
    graph = dict(ddf.__dask_graph__())
    tasks = [v for k, v in graph.items() if str(k).startswith("downlink-classify-")]
    assert len(tasks) == 4
    deps = set().union(*(t.dependencies for t in tasks))
    assert len(deps) == 1
    (shipped,) = deps
    assert str(shipped).startswith("TextureClassifier-")
    assert shipped not in graph
    assert len(client.who_has().get(shipped, ())) == 2, "not on both workers"
    assert len(ddf.compute()) == 8


def test_the_classifier_is_one_graph_key_without_a_client(monkeypatch, tmp_path):
    """Without a distributed Client the classifier is one key that every partition's task
    depends on (so a scheduler ships it once per worker)."""
    monkeypatch.setattr(ddl, "_active_client", lambda: None)
    paths = []
    rng = np.random.default_rng(11)
    for i in range(5):
        p = tmp_path / f"{i}.png"
        png(p, rng.integers(0, 256, (48, 64)))
        paths.append(p)
    ddf = ddl.classify_archive(paths, blocksize=2)
    graph = dict(ddf.__dask_graph__())
    keys = [k for k in graph if str(k).startswith("downlink-classifier-")]
    assert len(keys) == 1
    tasks = [k for k in graph if "downlink-classify-" in str(k)]
    assert len(tasks) == 3
    got = ddf.compute(scheduler="sync")
    labels, probs = downlink.TextureClassifier.default().classify([str(p) for p in paths])
    assert list(got["predicted"]) == labels
    np.testing.assert_array_equal(got[PROBS].to_numpy(), probs)
    assert list(got["path"]) == [str(p) for p in paths]


def test_data_on_error_record_and_raise(manifest, classified, client, tmp_path):
    """One corrupt file among good ones: "record" gives its row an error naming it (and NaN,
    None), the others the answers they have alone; "raise" fails naming it."""
    good = list(manifest["path"][:6])
    bad = tmp_path / "broken.jpg"
    bad.write_bytes(b"\xff\xd8\xff\xe0 not a jpeg at all" * 10)
    paths = good[:4] + [str(bad)] + good[4:]
    got = ddl.classify_archive(paths, blocksize=3, on_error="record").compute()
    assert list(got.columns) == COLUMNS + ["error"]
    assert list(got["path"]) == paths
    assert "broken.jpg" in got.loc[4, "error"]
    assert pd.isna(got.loc[4, "predicted"])
    assert got.loc[4, PROBS + NOVELTY].isna().all()
    fine = got.drop(index=4)
    assert fine["error"].isna().all()
    want = classified.iloc[:6]
    assert list(fine["predicted"]) == list(want["predicted"])
    pd.testing.assert_frame_equal(fine[COLUMNS].reset_index(drop=True),
                                  want[COLUMNS].reset_index(drop=True), check_exact=True)
    with pytest.raises(downlink.DownlinkError, match="broken.jpg"):
        ddl.classify_archive(paths, blocksize=3).compute()


def test_classify_archive_arguments():
    with pytest.raises(downlink.DownlinkError, match="on_error"):
        ddl.classify_archive(["a.png"], on_error="skip")
    with pytest.raises(downlink.DownlinkError, match="blocksize"):
        ddl.classify_archive(["a.png"], blocksize=0)
    with pytest.raises(downlink.DownlinkError, match="one path"):
        ddl.classify_archive("a.png")
    empty = ddl.classify_archive([]).compute(scheduler="sync")
    assert list(empty.columns) == COLUMNS and len(empty) == 0


# ---------------------------------------------------------------- plan_traverses

def reference(group, budget=None, cost_budget=None, evidence="soft", **options):
    """select, posterior and per-image residual entropies of one traverse, directly."""
    hmm = downlink.default_model()
    clf = downlink.TextureClassifier.default()
    if evidence == "soft":
        ev = {"lik": downlink.soft_evidence(group[PROBS].to_numpy(), clf.class_frequencies)}
    else:
        ev = {"obs": list(group["predicted"])}
    if budget is not None:
        sel = downlink.select(hmm, budget=budget, **ev, **options)
    else:
        sel = downlink.select(hmm, cost_budget=cost_budget, costs=group["cost"].to_numpy(),
                              **ev, **options)
    return sel, hmm.posterior(**ev), ev


def check_against_select(plan, frame, by="traverse", order="sclk", **kwargs):
    for name in sorted(frame[by].unique()):
        rows = in_order(plan, name, by, order)
        sel, post, ev = reference(in_order(frame, name, by, order), **kwargs)
        assert np.flatnonzero(rows["selected"].to_numpy()).tolist() == sel.selected.tolist()
        assert (rows["expected_residual_entropy_bits"] == sel.expected_residual_entropy_bits).all()
        np.testing.assert_array_equal(rows[[f"posterior_{s}" for s in STATES]].to_numpy(),
                                      post.marginals)
        np.testing.assert_array_equal(rows["entropy_before_bits"].to_numpy(), post.entropy_bits)
        after = rows["entropy_after_bits"].to_numpy()
        assert (after[rows["selected"].to_numpy()] == 0).all()
        assert after.sum() == pytest.approx(sel.expected_residual_entropy_bits, abs=1e-9)
        hmm = downlink.default_model()
        assert downlink.evaluate(hmm, sel.selected, **ev) == pytest.approx(
            sel.expected_residual_entropy_bits, abs=1e-12)


def test_entropy_after_is_the_expected_conditional_entropy_by_enumeration():
    """entropy_after_bits of each image is E[H(X_t | X_S, evidence)] by brute force (every
    label sequence of a 7-image traverse enumerated)."""
    frame = synthetic(seed=21, sizes=(7,))
    plan = ddl.plan_traverses(frame, budget=2).sort_values("sclk", kind="mergesort")
    rows = frame.sort_values("sclk", kind="mergesort")
    hmm = downlink.default_model()
    lik = downlink.soft_evidence(rows[PROBS].to_numpy(),
                                 downlink.TextureClassifier.default().class_frequencies)
    xs, p = likelihoods(hmm.initial, hmm.transition, lik)
    p = p / p.sum()
    chosen = np.flatnonzero(plan["selected"])
    key = xs[:, chosen[0]] * 3 + xs[:, chosen[1]]
    for t in range(7):
        want = 0.0
        for k in np.unique(key):
            pk = p[key == k]
            cond = np.bincount(xs[key == k, t], weights=pk, minlength=3) / pk.sum()
            cond = cond[cond > 0]
            want -= pk.sum() * np.sum(cond * np.log2(cond))
        assert plan["entropy_after_bits"].iloc[t] == pytest.approx(want, abs=1e-10), t
    assert plan["entropy_after_bits"].max() > 0.05  # not a traverse without uncertainty


def test_plan_traverses_pandas_equals_select():
    frame = synthetic()
    plan = ddl.plan_traverses(frame, budget=3)
    assert list(plan.columns) == list(frame.columns) + NEW
    pd.testing.assert_frame_equal(plan[frame.columns], frame)
    assert plan["selected"].dtype == bool and plan["selected"].sum() == 9
    check_against_select(plan, frame, budget=3)


def test_plan_traverses_hard_evidence_and_options():
    frame = synthetic(seed=8)
    plan = ddl.plan_traverses(frame, budget=2, evidence="hard", method="greedy")
    check_against_select(plan, frame, budget=2, evidence="hard", method="greedy")


def test_plan_traverses_cost_budget():
    frame = synthetic(seed=5)
    plan = ddl.plan_traverses(frame, cost_budget=5)
    check_against_select(plan, frame, cost_budget=5)
    for name in "abc":
        rows = plan[plan["traverse"] == name]
        assert rows.loc[rows["selected"], "cost"].sum() <= 5
    renamed = frame.rename(columns={"cost": "bytes"})
    again = ddl.plan_traverses(renamed, cost_budget=5, cost_column="bytes")
    np.testing.assert_array_equal(again["selected"], plan["selected"])


def test_plan_traverses_dask_equals_pandas_for_any_partitioning():
    frame = synthetic(seed=13, sizes=(12, 3, 8))
    frame.index = frame.index * 10 + 5  # an index that is not 0..n-1 is kept as it is
    with pytest.warns(UserWarning, match="traverse 'b'"):
        want = ddl.plan_traverses(frame, budget=4)
    for n in [1, 2, 3, 7]:
        ddf = dd.from_pandas(frame, npartitions=n, sort=False)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            lazy = ddl.plan_traverses(ddf, budget=4)
            assert isinstance(lazy, dd.DataFrame)
            got = lazy.compute(scheduler="sync").loc[frame.index]
        pd.testing.assert_frame_equal(got, want, check_exact=True, check_dtype=False)
        for column in NEW:
            assert got[column].dtype == want[column].dtype, column


def test_a_short_traverse_is_returned_whole_with_a_warning():
    frame = synthetic(sizes=(6, 2, 4))
    with pytest.warns(UserWarning, match=r"traverse 'b': 2 images, fewer than the budget of 3: "
                      r"every image is selected"):
        plan = ddl.plan_traverses(frame, budget=3)
    short = plan[plan["traverse"] == "b"]
    assert short["selected"].all()
    assert (short["entropy_after_bits"] == 0).all()
    assert (short["expected_residual_entropy_bits"] == 0).all()


def test_an_image_without_classification_is_uniform_evidence():
    """Rows recorded as errors (NaN probabilities, no label) enter as uniform likelihoods."""
    frame = synthetic(sizes=(8,))
    rows = frame.sort_values("sclk", kind="mergesort")
    bad = rows.index[3]
    frame.loc[bad, PROBS] = np.nan
    frame.loc[bad, "predicted"] = None
    hmm = downlink.default_model()
    clf = downlink.TextureClassifier.default()
    rows = frame.sort_values("sclk", kind="mergesort")
    probs = rows[PROBS].to_numpy()
    lik = downlink.soft_evidence(np.nan_to_num(probs, nan=1.0), clf.class_frequencies)
    lik[3] = 1.0
    want = downlink.select(hmm, lik=lik, budget=3)
    plan = ddl.plan_traverses(frame, budget=3).loc[rows.index]
    assert np.flatnonzero(plan["selected"]).tolist() == want.selected.tolist()
    assert plan["expected_residual_entropy_bits"].iloc[0] == want.expected_residual_entropy_bits
    symbols = list(hmm.symbol_names)
    lik = np.ones((8, 3))
    for t, name in enumerate(rows["predicted"]):
        if isinstance(name, str):
            lik[t] = hmm.emission[:, symbols.index(name)]
    want = downlink.select(hmm, lik=lik, budget=3)
    plan = ddl.plan_traverses(frame, budget=3, evidence="hard").loc[rows.index]
    assert np.flatnonzero(plan["selected"]).tolist() == want.selected.tolist()
    assert plan["expected_residual_entropy_bits"].iloc[0] == want.expected_residual_entropy_bits


def test_plan_traverses_ties_of_order_follow_the_index():
    frame = synthetic(sizes=(6,))
    frame["sclk"] = 7
    plan = ddl.plan_traverses(frame, budget=2)
    sel, _, _ = reference(frame.sort_index(), budget=2)
    assert np.flatnonzero(plan.sort_index()["selected"]).tolist() == sel.selected.tolist()


@pytest.mark.parametrize("kwargs, column", [
    ({"by": "site"}, "site"),
    ({"order": "time"}, "time"),
    ({"cost_budget": 4, "cost_column": "bytes"}, "bytes"),
])
def test_a_missing_column_is_named(kwargs, column):
    frame = synthetic()
    kwargs = {"budget": 2, **kwargs}
    if "cost_budget" in kwargs:
        del kwargs["budget"]
    for f in [frame, dd.from_pandas(frame, npartitions=2)]:
        with pytest.raises(downlink.DownlinkError, match=f"no column '{column}'"):
            ddl.plan_traverses(f, **kwargs)


def test_plan_traverses_errors():
    frame = synthetic()
    with pytest.raises(downlink.DownlinkError, match="no column 'p_sand'"):
        ddl.plan_traverses(frame.drop(columns="p_sand"), budget=2)
    with pytest.raises(downlink.DownlinkError, match="no column 'predicted'"):
        ddl.plan_traverses(frame.drop(columns="predicted"), budget=2, evidence="hard")
    with pytest.raises(downlink.DownlinkError, match="exactly one of budget and cost_budget"):
        ddl.plan_traverses(frame)
    with pytest.raises(downlink.DownlinkError, match="exactly one of budget and cost_budget"):
        ddl.plan_traverses(frame, budget=2, cost_budget=3)
    with pytest.raises(downlink.DownlinkError, match="evidence"):
        ddl.plan_traverses(frame, budget=2, evidence="fuzzy")
    with pytest.raises(downlink.DownlinkError, match="must"):
        ddl.plan_traverses(frame, budget=2, must=[0])
    fractional = frame.assign(cost=np.where(frame["traverse"] == "c", 1.5, 1.0))
    with pytest.raises(downlink.DownlinkError, match="traverse 'c': column 'cost' has a cost that"):
        ddl.plan_traverses(fractional, cost_budget=3)
    with pytest.raises(downlink.DownlinkError, match="traverse 'a': .*method"):
        ddl.plan_traverses(frame, budget=2, method="psychic")
    with pytest.raises(downlink.DownlinkError, match="already has a column 'selected'"):
        ddl.plan_traverses(frame.assign(selected=True), budget=2)


def test_data_plan_traverses_on_the_cluster(manifest, classified, client):
    """The archive joined with its manifest, planned per site: pandas and Dask input (1, 2, 5
    partitions, on the cluster) agree exactly, and each site's selection is select's."""
    frame = classified.merge(manifest[["path", "site", "sclk"]], on="path", how="left")
    with pytest.warns(UserWarning, match="traverse 2"):
        want = ddl.plan_traverses(frame, by="site", budget=4)
    for n in [1, 2, 5]:
        ddf = dd.from_pandas(frame, npartitions=n, sort=False)
        got = ddl.plan_traverses(ddf, by="site", budget=4).compute().loc[frame.index]
        pd.testing.assert_frame_equal(got, want, check_exact=True, check_dtype=False)
    long = frame[frame["site"] != 2]
    check_against_select(want[want["site"] != 2], long, by="site", budget=4)
    assert want["selected"].sum() == 4 * 4 + 3


# ---------------------------------------------------------------- write_plans

PLAN_FILES = ["plan.csv", "plan.json", "report.html"]


def tree(folder):
    """Every file under `folder` by relative path, with its bytes."""
    folder = pathlib.Path(folder)
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def sites_frame(manifest, classified):
    """The classified images joined with their site, sclk and label."""
    return classified.merge(manifest[["path", "site", "sclk", "label"]], on="path", how="left")


def run_cli(manifest_csv, out, budget=4, *more):
    cli = cli_path()
    if cli is None:
        pytest.skip("needs the downlink binary (DOWNLINK_BIN, target/release or PATH)")
    images = str(data_folder() / "images")
    given = ["--budget", str(budget)] if budget is not None else []
    subprocess.run([cli, "run", "--images", images, "--manifest", str(manifest_csv), *given,
                    *more, "--out", str(out)], check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def with_features(manifest, client):
    """classify_archive of the manifest's images with their feature vectors, on the cluster."""
    return ddl.classify_archive(list(manifest["path"]), blocksize=50, features=True).compute()


def test_data_features_are_the_classifiers(with_features, classified):
    """The feature columns do not change the classification; one per feature name."""
    names = downlink.TextureClassifier.default().feature_names
    cols = [f"feature_{j}" for j in range(len(names))]
    assert list(with_features.columns) == list(classified.columns) + cols
    pd.testing.assert_frame_equal(with_features[list(classified.columns)], classified,
                                  check_exact=True)
    assert np.isfinite(with_features[cols].to_numpy()).all()


def test_data_write_plans_on_the_cluster_equal_run(manifest, with_features, client, tmp_path):
    """Planned and written on the cluster (3 partitions, the workers staging the plans): every
    site's plan.csv, plan.json and report.html are those of `downlink run` on the manifest
    write_plans wrote, byte for byte; a site shorter than the budget is returned whole."""
    frame = dd.from_pandas(sites_frame(manifest, with_features), npartitions=3, sort=False)
    result = ddl.plan_traverses(frame, by="site", budget=4)
    out = tmp_path / "plans"
    index = ddl.write_plans(result, out)
    sites = sorted(manifest["site"].unique())
    assert list(index["folder"]) == [str(s) for s in sites]
    assert (out / "index.csv").is_file() and sorted(p.name for p in out.iterdir()) == sorted(
        [str(s) for s in sites] + ["index.csv"])
    sizes = manifest.groupby("site").size()
    assert list(index["selected"]) == [min(4, sizes[s]) for s in sites]
    # The frame's columns are the plans' numbers, exactly.
    planned = result.compute()
    for s in sites:
        plan = json.loads((out / str(s) / "plan.json").read_text())
        rows = planned[planned["site"] == s].sort_values("sclk", kind="mergesort")
        assert list(rows["selected"]) == [im["selected"] for im in plan["images"]]
        for j, state in enumerate(STATES):
            assert list(rows[f"posterior_{state}"]) == [im["posterior"][j] for im in plan["images"]]
        for col in ["entropy_before_bits", "entropy_after_bits"]:
            assert list(rows[col]) == [im[col] for im in plan["images"]]
        assert rows["expected_residual_entropy_bits"].iloc[0] == plan[
            "expected_residual_entropy_bits"]
    for s in sites:
        if sizes[s] < 4:
            continue
        run_cli(out / str(s) / "manifest.csv", tmp_path / f"run{s}")
        for f in PLAN_FILES:
            assert (out / str(s) / f).read_bytes() == (tmp_path / f"run{s}" / f).read_bytes(), (s, f)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_data_write_plans_without_features_classify_again(manifest, classified, tmp_path):
    """A pandas frame without the feature columns: the images are classified again, and the
    plans are still run's."""
    frame = sites_frame(manifest, classified)
    frame = frame[frame["site"] == frame["site"].iloc[-1]]
    out = tmp_path / "plans"
    ddl.write_plans(ddl.plan_traverses(frame, by="site", budget=3), out)
    s = str(frame["site"].iloc[0])
    run_cli(out / s / "manifest.csv", tmp_path / "run", budget=3)
    for f in PLAN_FILES:
        assert (out / s / f).read_bytes() == (tmp_path / "run" / f).read_bytes(), f


def test_data_write_plans_with_a_byte_budget_equal_run(manifest, with_features, tmp_path):
    """A budget in bytes (the JPEGs' file sizes): the plans are run's with --cost-budget."""
    frame = sites_frame(manifest, with_features).copy()  # one block per dtype
    frame["bytes"] = [pathlib.Path(p).stat().st_size for p in frame["path"]]
    frame = frame[frame["site"].isin(sorted(frame["site"].unique())[-2:])]
    out = tmp_path / "plans"
    result = ddl.plan_traverses(frame, by="site", cost_budget=60_000, cost_column="bytes")
    ddl.write_plans(result, out)
    for s in sorted(frame["site"].unique()):
        run_cli(out / str(s) / "manifest.csv", tmp_path / f"run{s}", None, "--cost-budget",
                "60000", "--cost-column", "bytes")
        for f in PLAN_FILES:
            assert (out / str(s) / f).read_bytes() == (tmp_path / f"run{s}" / f).read_bytes(), (s, f)


def test_data_write_plans_is_all_or_nothing(manifest, with_features, tmp_path):
    """A failure in one traverse leaves the folder as it was (no plan of the new set, no
    staging folder); a folder of the user's is never replaced; a second write replaces the
    first whole."""
    frame = sites_frame(manifest, with_features)
    frame = frame[frame["site"].isin(sorted(frame["site"].unique())[-2:])]
    result = ddl.plan_traverses(frame, by="site", budget=3)
    out = tmp_path / "plans"
    ddl.write_plans(result, out)
    before = tree(out)
    last = result["site"].max()
    tampered = result.copy()
    rows = tampered.index[tampered["site"] == last]
    tampered.loc[rows, "selected"] = np.roll(tampered.loc[rows, "selected"].to_numpy(), 1)
    with pytest.raises(downlink.DownlinkError, match=f"traverse {last}: the plan returns"):
        ddl.write_plans(tampered, out)
    assert tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["plans"]
    # Fewer traverses the second time: the folder holds the new set only.
    one = ddl.plan_traverses(frame[frame["site"] == last], by="site", budget=2)
    ddl.write_plans(one, out)
    assert sorted(p.name for p in out.iterdir()) == [str(last), "index.csv"]
    assert b'"budget": 2' in (out / str(last) / "plan.json").read_bytes()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    with pytest.raises(downlink.DownlinkError, match="not empty and has no index.csv"):
        ddl.write_plans(one, mine)
    assert tree(mine) == {"notes.txt": b"keep"}


def test_write_plans_errors(tmp_path):
    """A frame that did not come from plan_traverses, a traverse with an image not classified
    and traverse names that share a folder are named, and nothing is written."""
    frame = synthetic()
    with pytest.raises(downlink.DownlinkError, match="does not carry the options"):
        ddl.write_plans(frame, tmp_path / "a")
    with pytest.raises(downlink.DownlinkError, match="expected a pandas or Dask DataFrame"):
        ddl.write_plans([1, 2], tmp_path / "a")
    result = ddl.plan_traverses(frame, budget=2)
    bad = result.assign(error=np.where(result["traverse"] == "b", "cannot decode", None))
    with pytest.raises(downlink.DownlinkError, match="traverse 'b': b/.* was not classified"):
        ddl.write_plans(bad, tmp_path / "a")
    clash = ddl.plan_traverses(frame.assign(traverse=frame["traverse"].map(
        {"a": "x/y", "b": "x_y", "c": "z"})), budget=2)
    with pytest.raises(downlink.DownlinkError, match="would both be written to the folder 'x_y'"):
        ddl.write_plans(clash, tmp_path / "a")
    assert list(tmp_path.iterdir()) == []


BLOCK_DOWNLINK = """
import sys


class _NoDownlink:
    \"\"\"Makes `import downlink` fail in this worker, as if the package were not installed.\"\"\"

    def find_spec(self, name, path=None, target=None):
        if name == "downlink" or name.startswith("downlink."):
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None


sys.meta_path.insert(0, _NoDownlink())
"""


def test_a_worker_without_the_package_is_named(tmp_path):
    """On a cluster whose worker cannot import downlink, classify_archive, plan_traverses and
    write_plans refuse at once with a DownlinkError naming the worker and the fix."""
    from distributed import Client, LocalCluster

    script = tmp_path / "no_downlink.py"
    script.write_text(BLOCK_DOWNLINK)
    frame = ddl.plan_traverses(synthetic(), budget=2)
    with LocalCluster(n_workers=1, processes=True, threads_per_worker=1, dashboard_address=None,
                      silence_logs=logging.ERROR, preload=[str(script)]) as cluster, \
            Client(cluster) as c:
        worker = next(iter(c.scheduler_info()["workers"]))
        message = f"worker {worker}: cannot import downlink .*pip install"
        with pytest.raises(downlink.DownlinkError, match=message):
            ddl.classify_archive(["a.png"])
        with pytest.raises(downlink.DownlinkError, match=message):
            ddl.plan_traverses(dd.from_pandas(synthetic(), npartitions=2), budget=2)
        with pytest.raises(downlink.DownlinkError, match=message):
            ddl.write_plans(dd.from_pandas(frame, npartitions=1), tmp_path / "plans")
    assert not (tmp_path / "plans").exists()


# ---------------------------------------------------------------- the stub

def test_the_stub_matches_the_module():
    stub_path = ROOT / "python" / "downlink" / "dask.pyi"
    stub = types.ModuleType("downlink_dask_stub")
    exec(compile(stub_path.read_text(), str(stub_path), "exec"), stub.__dict__)
    for name in ddl.__all__:
        ours, theirs = inspect.signature(getattr(ddl, name)), inspect.signature(getattr(stub, name))
        assert [(p.name, p.kind, p.default) for p in ours.parameters.values()] == [
            (p.name, p.kind, p.default) for p in theirs.parameters.values()], name
        assert getattr(stub, name).__doc__ and getattr(ddl, name).__doc__
