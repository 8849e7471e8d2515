"""Archive-scale classification and planning on Dask.

:func:`classify_archive` classifies any number of images as a Dask DataFrame (one row per image:
``path``, ``predicted``, ``p_<class>``..., the columns of ``downlink texture classify``), the
classifier shipped to each worker once. :func:`plan_traverses` takes such a frame (pandas or
Dask) joined with traverse metadata and plans every traverse with :func:`downlink.select`,
adding the posterior, the entropies before and after the return and the selection.

Dask is the scheduler: the functions build ordinary Dask collections, so they run on the local
threaded scheduler, on a ``distributed.LocalCluster`` or on any cluster a
``distributed.Client(address)`` is connected to. The answers do not depend on the number of
workers or partitions: each image is classified alone by the same library call, and each
traverse is planned whole in one task.

Needs ``dask[dataframe]`` and pandas (``pip install downlink[dask]``); ``distributed`` only for
a cluster.
"""

import hashlib
import inspect
import json
import os
import warnings

import numpy as np
import pandas as pd

import dask
import dask.dataframe as dd

from . import DownlinkError, Hmm, TextureClassifier, default_model, select, soft_evidence
from ._downlink import _commit_folder, _plan_classified, _residual_entropies, _stage_folder

__all__ = ["classify_archive", "plan_traverses", "write_plans"]

# The keyword of DataFrame.shuffle that chooses the method ("shuffle" before dask 2024).
_SHUFFLE_METHOD = ("shuffle_method" if "shuffle_method" in inspect.signature(dd.DataFrame.shuffle)
                   .parameters else "shuffle")

_ON_ERROR = ("raise", "record")
_EVIDENCE = ("soft", "hard")
# Keywords of select that are per-image or drawn from the frame, so not options of every traverse.
_PER_TRAVERSE = ("obs", "lik", "costs", "must", "must_not", "known", "map", "positions", "sigma",
                 "map_trust", "hmm")


def _classifier_arg(classifier):
    if classifier is None:
        return TextureClassifier.default()
    if isinstance(classifier, TextureClassifier):
        return classifier
    if isinstance(classifier, (str, os.PathLike)):
        return TextureClassifier.load(classifier)
    raise DownlinkError(
        f"classifier: expected a TextureClassifier, a path or None, got {type(classifier).__name__}"
    )


# The novelty columns `texture classify` writes after the probabilities when the classifier
# has a novelty model: the percentile among the training images' out-of-fold scores, the score
# and the features that explain most of it.
_NOVELTY = ("novelty", "novelty_score", "novelty_features")


def _has_novelty(classifier):
    return json.loads(classifier.to_json()).get("novelty") is not None


def _block_frame(paths, labels, probs, errors, novelty, classes, start, on_error, features=None):
    """One partition: the rows of `paths`, index start..start+len-1; `novelty` None (no
    novelty model) or a (percentile, score, explanation) or None per image; `features` None
    (not asked for) or an (n, f) array (NaN rows for images not classified)."""
    data = {
        "path": pd.Series(paths, dtype=object),
        "predicted": pd.Series(labels, dtype=object),
    }
    for j, c in enumerate(classes):
        data[f"p_{c}"] = probs[:, j]
    if novelty is not None:
        data["novelty"] = np.array([np.nan if v is None else v[0] for v in novelty], dtype=float)
        data["novelty_score"] = np.array([np.nan if v is None else v[1] for v in novelty],
                                         dtype=float)
        data["novelty_features"] = pd.Series([None if v is None else v[2] for v in novelty],
                                             dtype=object)
    if features is not None:
        for j in range(features.shape[1]):
            data[f"feature_{j}"] = features[:, j]
    if on_error == "record":
        data["error"] = pd.Series(errors, dtype=object)
    frame = pd.DataFrame(data)
    frame.index = pd.RangeIndex(start, start + len(paths))
    return frame


def _classify_block(paths, classifier, on_error, start, novelty, features=False):
    """Classifies one partition's images (a task; `classifier` arrives once per worker) by
    the library call of `texture classify`."""
    classes = classifier.classes
    n, c = len(paths), len(classes)
    labels = [None] * n
    probs = np.full((n, c), np.nan)
    errors = [None] * n
    found = [None] * n
    vectors = np.full((n, len(classifier.feature_names) if features else 0), np.nan)
    try:
        index, p, found, f = classifier._analyse(paths, features)
        labels, probs = [classes[i] for i in index], np.asarray(p, dtype=np.float64).reshape(n, c)
        if features:
            vectors[:] = f
    except DownlinkError:
        if on_error == "raise":
            raise
        # One image at a time, to find the bad ones: the same call per image, so the good ones
        # get the answers the block would have given.
        found = [None] * n
        for i, path in enumerate(paths):
            try:
                index, p, one, f = classifier._analyse([path], features)
            except DownlinkError as e:
                errors[i] = str(e)
                continue
            labels[i], probs[i], found[i] = classes[index[0]], p[0], one[0]
            if features:
                vectors[i] = f[0]
    return _block_frame(paths, labels, probs, errors, found if novelty else None, classes,
                        start, on_error, vectors if features else None)


def _active_client():
    """The distributed Client of this context, or None (no distributed, or no Client)."""
    try:
        from distributed import get_client
    except ImportError:
        return None
    try:
        return get_client()
    except ValueError:
        return None


def _check_workers(client):
    """Refuses a cluster with a worker that cannot import this package, or has another
    version of it: one DownlinkError naming the first such worker (instead of a failed
    unpickling inside Dask). Workers that join later are not checked."""
    from . import __version__
    # `eval` of a fixed expression: a builtin, so the check itself unpickles on any worker.
    got = client.run(eval, "__import__('downlink').__version__", on_error="return")
    for worker, version in sorted(got.items()):
        if isinstance(version, BaseException):
            raise DownlinkError(
                f"worker {worker}: cannot import downlink ({type(version).__name__}: "
                f"{version}); install the package on every worker: pip install "
                f"\"downlink[dask]\"")
        if version != __version__:
            raise DownlinkError(
                f"worker {worker}: downlink {version}, here {__version__}; install the same "
                f"version on every worker")


def _classifier_token(classifier):
    return hashlib.sha256(classifier.to_json().encode()).hexdigest()[:32]


def classify_archive(paths, classifier=None, *, blocksize=64, on_error="raise", features=False):
    """Classifies images as a Dask DataFrame, one row per image in input order.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        The images (regular files the classifier reads: PNG, JPEG, TIFF...).
    classifier : TextureClassifier, path or None, default None
        None is :meth:`downlink.TextureClassifier.default` (the built-in AI4Mars Navcam
        classifier); a path is read with :meth:`~downlink.TextureClassifier.load`.
    blocksize : int, default 64
        Images per partition (and per task); the last partition holds the rest.
    on_error : {"raise", "record"}, default "raise"
        "raise": an image that cannot be read fails the computation with a
        :class:`downlink.DownlinkError` naming the file. "record": adds an ``error`` column
        (the library's message, None for an image classified) and gives that image
        ``predicted`` None and NaN probabilities and novelty.
    features : bool, default False
        Adds the columns ``feature_0`` ... ``feature_<f-1>``: each image's feature vector (NaN
        for an image not classified), what the novelty and the model-fit check are computed
        from. :func:`write_plans` uses them to write the reports without classifying the
        images again.

    Returns
    -------
    dask.dataframe.DataFrame
        Columns ``path``, ``predicted``, ``p_<class>`` per class in the classifier's order,
        then, when the classifier has a novelty model (the built-in one has), ``novelty`` (the
        percentile among the training images' scores), ``novelty_score`` and
        ``novelty_features`` (the columns of ``downlink texture classify``, with ``path`` for
        its ``file``), ``feature_<j>`` when asked for, and ``error`` with ``on_error="record"``;
        index 0..n-1 with known
        divisions. Lazy: nothing is read until it is computed.

    Notes
    -----
    The classifier is shipped to each worker once, not once per task: with a distributed
    Client active it is scattered to every worker (``broadcast=True``); otherwise it is one
    key of the graph that every partition depends on. It travels as its classifier.json. A
    frame built under a Client holds the scattered copy, so compute it on that Client.
    Each image is classified by the same library call as ``downlink texture classify``, so
    the answers do not depend on ``blocksize`` or the number of workers. Time is linear in the
    number of images, ``ceil(n / blocksize)`` tasks; a worker holds one partition's images.
    """
    if on_error not in _ON_ERROR:
        raise DownlinkError(f"on_error: expected 'raise' or 'record', got {on_error!r}")
    if not isinstance(features, (bool, np.bool_)):
        raise DownlinkError(f"features: expected True or False, got {features!r}")
    features = bool(features)
    if isinstance(blocksize, bool) or not isinstance(blocksize, (int, np.integer)) or blocksize < 1:
        raise DownlinkError(f"blocksize: expected a positive integer, got {blocksize!r}")
    blocksize = int(blocksize)
    if isinstance(paths, (str, bytes, os.PathLike)):
        raise DownlinkError("paths: expected a sequence of image paths, got one path")
    paths = [os.fspath(p) for p in paths]
    clf = _classifier_arg(classifier)
    classes = clf.classes
    novelty = _has_novelty(clf)
    meta = _block_frame([], [], np.empty((0, len(classes))), [], [] if novelty else None,
                        classes, 0, on_error,
                        np.empty((0, len(clf.feature_names))) if features else None)
    if not paths:
        return dd.from_pandas(meta, npartitions=1)
    token = _classifier_token(clf)
    client = _active_client()
    if client is not None:
        _check_workers(client)
        # Keyed by the classifier's content: a second archive with the same one reuses it.
        shipped = client.scatter(clf, broadcast=True, hash=True)
    else:
        shipped = dask.delayed(clf, name=f"downlink-classifier-{token}")
    starts = list(range(0, len(paths), blocksize))
    parts = []
    for s in starts:
        block = paths[s:s + blocksize]
        key = dask.base.tokenize(token, block, s, on_error, features)
        parts.append(dask.delayed(_classify_block, pure=True)(
            block, shipped, on_error, s, novelty, features,
            dask_key_name=f"downlink-classify-{key}"))
    divisions = starts + [len(paths) - 1]
    return dd.from_delayed(parts, meta=meta, divisions=divisions, verify_meta=False)


def _columns(by):
    return [by] if isinstance(by, str) else list(by)


def _check_columns(columns, needed, what):
    for name in needed:
        if name not in columns:
            raise DownlinkError(f"{what}: the frame has no column {name!r}")


def _model_arg(model):
    if model is None:
        return default_model()
    if isinstance(model, Hmm):
        return model
    if isinstance(model, (str, os.PathLike)):
        return Hmm.load(model)
    raise DownlinkError(f"model: expected an Hmm, a path or None, got {type(model).__name__}")


def _plan_columns(states):
    return (["selected"] + [f"posterior_{s}" for s in states]
            + ["entropy_before_bits", "entropy_after_bits", "expected_residual_entropy_bits"])


def _plan_meta(meta, states):
    out = meta.iloc[:0].copy()
    out["selected"] = pd.Series([], dtype=bool)
    for s in states:
        out[f"posterior_{s}"] = pd.Series([], dtype=np.float64)
    for name in ["entropy_before_bits", "entropy_after_bits", "expected_residual_entropy_bits"]:
        out[name] = pd.Series([], dtype=np.float64)
    return out


def _traverse_name(key):
    if isinstance(key, tuple) and len(key) == 1:
        key = key[0]
    return repr(key.item() if isinstance(key, np.generic) else key)


def _evidence_of(group, spec):
    """(keyword, value) of select's evidence for one traverse (rows in traverse order)."""
    states = spec["states"]
    if spec["evidence"] == "soft":
        probs = group[[f"p_{s}" for s in states]].to_numpy(dtype=np.float64)
        missing = np.isnan(probs).any(axis=1)
        lik = soft_evidence(np.where(missing[:, None], 1.0, probs), spec["frequencies"])
        # An image without probabilities (recorded as an error) is uniform evidence.
        lik[missing] = 1.0
        return "lik", lik
    predicted = group["predicted"]
    absent = predicted.isna().to_numpy()
    names = [None if a else str(v) for v, a in zip(predicted.tolist(), absent)]
    if not absent.any():
        return "obs", names
    # Some images have no label: their evidence is uniform, the others' the emission column of
    # their label (the likelihood obs= stands for).
    emission = spec["hmm"].emission
    symbols = spec["hmm"].symbol_names
    lik = np.ones((len(names), len(states)))
    for t, name in enumerate(names):
        if name is not None:
            if name not in symbols:
                raise DownlinkError(f"predicted: {name!r} is not a symbol of the model {symbols}")
            lik[t] = emission[:, symbols.index(name)]
    return "lik", lik


def _plan_one(group, key, spec):
    """Plans one traverse (rows already in traverse order); the new columns as a dict."""
    hmm = spec["hmm"]
    states = spec["states"]
    name = _traverse_name(key)
    t_len = len(group)
    try:
        kind, value = _evidence_of(group, spec)
        ev = {kind: value}
        posterior = hmm.posterior(**ev)
        options = dict(spec["options"])
        if spec["budget"] is not None:
            budget = spec["budget"]
            if t_len < budget:
                warnings.warn(
                    f"traverse {name}: {t_len} image{'' if t_len == 1 else 's'}, fewer than the "
                    f"budget of {budget}: every image is selected", stacklevel=2)
                selected, er = np.arange(t_len), 0.0
            else:
                chosen = select(hmm, budget=budget, **ev, **options)
                selected, er = chosen.selected, chosen.expected_residual_entropy_bits
        else:
            column = spec["cost_column"]
            raw = group[column]
            if raw.isna().any():
                raise DownlinkError(f"column {column!r} has a missing cost")
            costs = raw.to_numpy()
            if not np.issubdtype(costs.dtype, np.integer):
                as_float = costs.astype(np.float64)
                if not np.all(as_float == np.round(as_float)):
                    raise DownlinkError(f"column {column!r} has a cost that is not an integer")
                costs = as_float
            costs = costs.astype(np.int64)
            chosen = select(hmm, cost_budget=spec["cost_budget"], costs=costs, **ev, **options)
            selected, er = chosen.selected, chosen.expected_residual_entropy_bits
        after = _residual_entropies(hmm, selected, **ev)
    except DownlinkError as e:
        raise DownlinkError(f"traverse {name}: {e}") from None
    mask = np.zeros(t_len, dtype=bool)
    mask[np.asarray(selected, dtype=np.int64)] = True
    out = {"selected": mask}
    marginals = posterior.marginals
    for j, s in enumerate(states):
        out[f"posterior_{s}"] = marginals[:, j]
    out["entropy_before_bits"] = posterior.entropy_bits
    out["entropy_after_bits"] = after
    out["expected_residual_entropy_bits"] = np.full(t_len, float(er))
    return out


# Where a planned frame keeps the options it was planned with (pandas `DataFrame.attrs`).
_ATTRS = "downlink"


def _options_record(spec, model, classifier, select_options):
    """The options of plan_traverses as plain values (kept in the frame's attrs, which pandas
    compares and copies): a model or classifier object as its text, a path as a str."""
    def arg(value, kind):
        if value is None:
            return None
        if isinstance(value, (str, os.PathLike)):
            return os.fspath(value)
        return {kind: value.to_toml() if kind == "toml" else value.to_json()}
    return {
        "by": spec["by"], "order": spec["order"], "evidence": spec["evidence"],
        "budget": spec["budget"],
        "cost_budget": None if spec["cost_budget"] is None else int(spec["cost_budget"]),
        "cost_column": spec["cost_column"], "model": arg(model, "toml"),
        "classifier": arg(classifier, "json"),
        "method": str(select_options.get("method", "optimal")),
        "seed": int(select_options.get("seed", 0)),
    }


def _traverse_order(rows):
    """Positions of one traverse's rows in traverse order: `order` ascending, ties by index
    (then position, for an index whose values do not compare), so the order does not depend on
    how the rows were partitioned."""
    try:
        return rows.sort_values(["order", "index", "pos"], kind="mergesort")["pos"].to_numpy()
    except TypeError:
        return rows.sort_values(["order", "pos"], kind="mergesort")["pos"].to_numpy()


def _traverses(frame, by, order):
    """(key, positions in traverse order) of every traverse of a pandas frame, by key."""
    if not len(frame):
        return
    pos = np.arange(len(frame))
    keys = frame[_columns(by)].reset_index(drop=True)
    if keys.isna().any().any():
        raise DownlinkError(f"column {by!r} has a missing traverse name")
    ordering = pd.DataFrame({"order": frame[order].to_numpy(),
                             "index": frame.index.to_numpy(), "pos": pos})
    if ordering["order"].isna().any():
        raise DownlinkError(f"column {order!r} has a missing value")
    for key, rows in keys.groupby(_columns(by), sort=True).indices.items():
        yield key, _traverse_order(ordering.iloc[rows])


def _plan_frame(frame, spec):
    """Plans every traverse of a pandas frame; rows in the frame's order, the new columns
    appended."""
    new = {c: np.empty(len(frame), dtype=bool if c == "selected" else np.float64)
           for c in spec["columns"]}
    for key, at in _traverses(frame, spec["by"], spec["order"]):
        got = _plan_one(frame.iloc[at], key, spec)
        for c, v in got.items():
            new[c][at] = v
    out = frame.copy()
    for c in spec["columns"]:
        out[c] = new[c]
    out.attrs[_ATTRS] = spec["attrs"]
    return out


def plan_traverses(frame, by="traverse", order="sclk", budget=None, cost_budget=None,
                   cost_column=None, model=None, evidence="soft", *, classifier=None,
                   **select_options):
    """Plans every traverse of a frame of classified images with :func:`downlink.select`.

    Parameters
    ----------
    frame : pandas.DataFrame or dask.dataframe.DataFrame
        One row per image: the output of :func:`classify_archive` joined with traverse
        metadata. Needs the columns `by`, `order`, ``p_<state>`` for every state of `model`
        (evidence "soft") or ``predicted`` (evidence "hard"), and `cost_column` with
        `cost_budget`. Rows with NaN probabilities or no ``predicted`` (``on_error="record"``)
        are uniform evidence.
    by : str or list of str, default "traverse"
        The column(s) naming each image's traverse.
    order : str, default "sclk"
        The column whose ascending order is the traverse order (ties: index order).
    budget : int, optional
        Images to select per traverse. A traverse with fewer images is returned whole (every
        image selected, ER 0) with a ``UserWarning`` naming it.
    cost_budget : int, optional
        Instead of `budget`: the most the selected images' integer costs may sum to, per
        traverse. Exactly one of `budget` and `cost_budget`.
    cost_column : str, optional
        The column of integer costs with `cost_budget`; None means "cost" (as
        :func:`downlink.plan_images`).
    model : Hmm, path or None, default None
        The traverse model; None is :func:`downlink.default_model`. Its states are the
        classifier's classes.
    evidence : {"soft", "hard"}, default "soft"
        "soft": the class probabilities through :func:`downlink.soft_evidence` as likelihoods
        (what ``downlink run`` uses); "hard": the ``predicted`` labels as discrete
        observations of the model's emission.
    classifier : TextureClassifier, path or None, default None
        Whose ``class_frequencies`` soft evidence divides by; None is the built-in classifier.
    **select_options
        Passed to :func:`downlink.select` for every traverse: ``method="optimal"``,
        ``seed=0``, ``route="auto"``, ``max_memory=2147483648``, ``tolerance=None``.

    Returns
    -------
    pandas.DataFrame or dask.dataframe.DataFrame
        The same kind as `frame`, with its columns and index, plus ``selected`` (bool),
        ``posterior_<state>`` per state, ``entropy_before_bits`` (H(X_t | evidence)),
        ``entropy_after_bits`` (E[H(X_t | returned images, evidence)], 0 for a selected image)
        and ``expected_residual_entropy_bits`` (the traverse's ER as ``select`` gives it, the
        sum of its ``entropy_after_bits`` up to rounding, on each of its rows). The options
        of the call are kept in ``attrs["downlink"]`` of the frame (of each partition on
        Dask), where :func:`write_plans` finds them. A pandas frame
        keeps its row order; a Dask one is shuffled by `by` (every traverse in one partition),
        so sort it by index after computing for the input order. On Dask the warning about a
        short traverse is raised where its task runs (a worker's log on a cluster).

    Raises
    ------
    DownlinkError
        A missing column (named), both or neither budget, a bad option, or the library's error
        on a traverse (named).

    Notes
    -----
    Each traverse is planned whole, in one task, by the same calls as
    :func:`downlink.select`, :meth:`downlink.Hmm.posterior` and :func:`downlink.evaluate`, so
    the answers do not depend on the partitioning or the number of workers. A traverse of T
    images on d states costs what ``select`` costs on it (the exact route: the segment costs in
    ``O(T^2 d^3)``, then the optimum; see docs/library.md, Complexity) plus ``O(T d^3)`` for
    the entropies; a Dask frame adds one shuffle of its rows.
    """
    if (budget is None) == (cost_budget is None):
        raise DownlinkError("give exactly one of budget and cost_budget")
    if evidence not in _EVIDENCE:
        raise DownlinkError(f"evidence: expected 'soft' or 'hard', got {evidence!r}")
    for name in _PER_TRAVERSE:
        if name in select_options:
            raise DownlinkError(
                f"{name}: not an option of plan_traverses (the evidence and costs come from the "
                f"frame)")
    if budget is not None and (isinstance(budget, bool)
                               or not isinstance(budget, (int, np.integer)) or budget < 0):
        raise DownlinkError(f"budget: expected a non-negative integer, got {budget!r}")
    if cost_budget is not None and cost_column is None:
        cost_column = "cost"
    hmm = _model_arg(model)
    states = list(hmm.state_names)
    spec = {
        "by": by, "order": order, "hmm": hmm, "states": states, "evidence": evidence,
        "budget": None if budget is None else int(budget), "cost_budget": cost_budget,
        "cost_column": cost_column, "options": select_options,
        "columns": _plan_columns(states), "frequencies": None,
    }
    spec["attrs"] = _options_record(spec, model, classifier, select_options)
    needed = _columns(by) + [order]
    if evidence == "soft":
        clf = _classifier_arg(classifier)
        classes = list(clf.classes)
        for s in states:
            if s not in classes:
                raise DownlinkError(
                    f"model state {s!r} is not a class of the classifier {classes}")
        freq = np.asarray(clf.class_frequencies, dtype=np.float64)
        spec["frequencies"] = np.array([freq[classes.index(s)] for s in states])
        needed += [f"p_{s}" for s in states]
    else:
        if hmm.emission is None:
            raise DownlinkError("evidence 'hard' needs a model with an emission matrix")
        needed.append("predicted")
    if cost_column is not None:
        needed.append(cost_column)
    _check_columns(list(frame.columns), needed, "plan_traverses")
    clash = [c for c in spec["columns"] if c in frame.columns]
    if clash:
        raise DownlinkError(f"plan_traverses: the frame already has a column {clash[0]!r}")
    if isinstance(frame, pd.DataFrame):
        return _plan_frame(frame, spec)
    if not isinstance(frame, dd.DataFrame):
        raise DownlinkError(
            f"frame: expected a pandas or Dask DataFrame, got {type(frame).__name__}")
    client = _active_client()
    if client is not None:
        _check_workers(client)
    meta = _plan_meta(frame._meta, states)
    meta.attrs[_ATTRS] = spec["attrs"]
    # The task-based shuffle runs on every scheduler (a frame of one row per image is small).
    # Each partition copied first: a copy is consolidated (one block per dtype), which keeps
    # pandas from warning about a fragmented frame in the shuffle of a wide frame (the
    # feature columns).
    frame = frame.map_partitions(pd.DataFrame.copy, meta=frame._meta)
    shuffled = frame.shuffle(on=_columns(by), **{_SHUFFLE_METHOD: "tasks"})
    return shuffled.map_partitions(_plan_frame, spec, meta=meta)


# The folder of plans: one sub-folder per traverse and this index, whose presence marks the
# folder as write_plans' own (so it may be replaced as a whole).
_INDEX = "index.csv"
# Columns classify_archive and plan_traverses add: not carried into the traverse's manifest.
_OURS = {"path", "predicted", "error", "selected", "known", "file",
         "entropy_before_bits", "entropy_after_bits", "expected_residual_entropy_bits",
         *_NOVELTY}
_OURS_PREFIXES = ("p_", "posterior_", "feature_")
_INDEX_COLUMNS = ["traverse", "folder", "images_folder", "images", "selected",
                  "expected_residual_entropy_bits", "prior_residual_entropy_bits"]


def _key_text(key):
    """A traverse key as text (the parts of a tuple key joined by '_')."""
    parts = key if isinstance(key, tuple) else (key,)
    return "_".join(str(p.item() if isinstance(p, np.generic) else p) for p in parts)


def _folder_name(key):
    """A traverse's folder name: its key's text, characters other than letters, digits, '.',
    '-' and '_' replaced by '_'."""
    text = _key_text(key)
    name = "".join(ch if ch.isascii() and (ch.isalnum() or ch in "._-") else "_" for ch in text)
    return name if name.strip(".") else f"_{name}"


def _object_arg(record, kind, load):
    """The classifier or model of an options record: None, a path, or the object from its
    text."""
    if record is None or isinstance(record, str):
        return record
    return load(record[kind])


def _manifest_of(rows, files):
    """The traverse's manifest: `file` (relative to the images folder), then the frame's own
    columns (the metadata joined in), without those of downlink."""
    keep = [c for c in rows.columns
            if c not in _OURS and not str(c).startswith(_OURS_PREFIXES)]
    out = pd.DataFrame({"file": files})
    for c in keep:
        out[str(c)] = rows[c].to_numpy()
    return out


def _images_folder(paths, images, name):
    """The folder the traverse's manifest is relative to, and each image's path in it."""
    try:
        base = images if images is not None else os.path.commonpath(
            [os.path.dirname(p) or "." for p in paths])
    except ValueError:
        raise DownlinkError(
            f"traverse {name}: its images are not under one folder (absolute and relative "
            f"paths, or other drives); give images=") from None
    base = os.fspath(base) or "."
    files = [os.path.relpath(p, base).replace(os.sep, "/") for p in paths]
    return base, files


def _write_traverse(rows, key, record, staging, folder, spec):
    """Stages one traverse's manifest.csv, plan.csv, plan.json and report.html; its index
    row."""
    name = _traverse_name(key)
    clf = spec["classifier"]
    classes = list(clf.classes)
    paths = [os.fspath(p) for p in rows["path"].tolist()]
    base, files = _images_folder(paths, spec["images"], name)
    sub = _folder_name(key)
    out = os.path.join(staging, sub)
    try:
        os.mkdir(out)
    except FileExistsError:
        raise DownlinkError(f"traverse {name}: its folder name {sub!r} is that of another "
                            f"traverse too; rename one") from None
    manifest = os.path.join(out, "manifest.csv")
    _manifest_of(rows, files).to_csv(manifest, index=False)
    predicted = [classes.index(str(v)) for v in rows["predicted"].tolist()]
    probs = rows[[f"p_{c}" for c in classes]].to_numpy(dtype=np.float64)
    width = len(clf.feature_names)
    features = None
    if all(f"feature_{j}" in rows.columns for j in range(width)) and width:
        features = rows[[f"feature_{j}" for j in range(width)]].to_numpy(dtype=np.float64)
    budget = record["budget"]
    if budget is not None:
        budget = min(budget, len(rows))  # a short traverse is returned whole
    try:
        plan = _plan_classified(
            base, manifest, os.path.join(folder, sub, "manifest.csv"), predicted, probs,
            features, spec["classifier_arg"], spec["model_arg"],
            budget, record["cost_budget"], record["cost_column"] or "cost", record["evidence"],
            record["method"], spec["baselines"], record["seed"], spec["label_column"],
            spec["thumbnail"])
    except DownlinkError as e:
        raise DownlinkError(f"traverse {name}: {e}") from None
    want = np.flatnonzero(rows["selected"].to_numpy(dtype=bool))
    if not np.array_equal(np.asarray(plan.selected), want):
        raise DownlinkError(
            f"traverse {name}: the plan returns images {list(plan.selected)} where the frame "
            f"has {list(want)}; write the frame plan_traverses returned, unchanged")
    plan.write(out)
    return {"traverse": _key_text(key), "folder": sub, "images_folder": base, "images": len(rows),
            "selected": len(plan.selected),
            "expected_residual_entropy_bits": plan.expected_residual_entropy_bits,
            "prior_residual_entropy_bits": plan.prior_residual_entropy_bits}


def _write_partition(part, staging, folder, settings):
    """Stages the plans of every traverse of one partition; their index rows."""
    record = part.attrs.get(_ATTRS)
    if record is None:
        if len(part) == 0:
            return pd.DataFrame({c: [] for c in _INDEX_COLUMNS})
        raise DownlinkError(
            "write_plans: the frame does not carry the options of plan_traverses "
            "(attrs['downlink']); give the frame plan_traverses returned, not a merge or a "
            "concatenation of it")
    spec = dict(settings)
    spec["classifier_arg"] = _object_arg(record["classifier"], "json", TextureClassifier.from_json)
    spec["model_arg"] = _object_arg(record["model"], "toml", Hmm.from_toml)
    spec["classifier"] = _classifier_arg(spec["classifier_arg"])
    traverses = list(_traverses(part, record["by"], record["order"]))
    seen = {}
    for key, _ in traverses:
        name = _folder_name(key)
        if name in seen:
            raise DownlinkError(
                f"traverses {_traverse_name(seen[name])} and {_traverse_name(key)} would both "
                f"be written to the folder {name!r}; rename one")
        seen[name] = key
    for key, at in traverses:
        rows = part.iloc[at]
        if "error" in rows.columns and rows["error"].notna().any():
            bad = rows[rows["error"].notna()].iloc[0]
            raise DownlinkError(f"traverse {_traverse_name(key)}: {bad['path']} was not "
                                f"classified ({bad['error']}); a plan needs every image")
    rows = [_write_traverse(part.iloc[at], key, record, staging, folder, spec)
            for key, at in traverses]
    return pd.DataFrame(rows, columns=_INDEX_COLUMNS)


def write_plans(result, folder, *, images=None, baselines=("periodic", "random"), thumbnail=96,
                label_column="label"):
    """Writes one plan and report per traverse of a frame :func:`plan_traverses` returned.

    Parameters
    ----------
    result : pandas.DataFrame or dask.dataframe.DataFrame
        The frame plan_traverses returned (its options are in ``attrs["downlink"]``), with the
        ``path``, ``predicted`` and ``p_<class>`` columns of :func:`classify_archive` (and
        ``feature_<j>``, from ``classify_archive(..., features=True)``, to write the reports
        without classifying the images again).
    folder : str or os.PathLike
        The folder to write: absent, empty, or written by write_plans before (it holds
        ``index.csv``); it is replaced as a whole.
    images : str or os.PathLike, optional
        The folder every traverse's manifest is relative to; None: each traverse's deepest
        folder holding all of its images.
    baselines : sequence of str, default ("periodic", "random")
        Methods scored beside the plan's, as ``downlink run --baselines``.
    thumbnail : int, default 96
        Longest side of the report's thumbnails in pixels (0: none).
    label_column : str, default "label"
        The column of true labels, used (for the accuracies) when the frame has it.

    Returns
    -------
    pandas.DataFrame
        The index written as ``index.csv``: per traverse its name, its folder, its images
        folder, the number of images and of returned images, and the ER and the prior ER.

    Notes
    -----
    For each traverse ``folder/<name>/`` holds ``manifest.csv`` (``file`` relative to the
    images folder, then the frame's own columns), and plan.csv, plan.json and report.html:
    those of ``downlink run --images IMAGES --manifest folder/<name>/manifest.csv --budget K
    --out folder/<name>`` with the same options, byte for byte, made by the same library call
    from the frame's classifications (the plan's selection is checked against the frame's).
    ``<name>`` is the traverse's key with characters other than letters, digits, ``.-_``
    replaced by ``_``. The whole folder is staged next to `folder` and put in its place in one
    rename, so readers see every old plan or every new one, never a mix; on a cluster the
    workers write the staged plans, so `folder` must be on a file system they share. A
    traverse with an image that was not classified (``on_error="record"``) is an error
    naming it. Time: that of ``downlink run`` on each traverse without its classification
    (with the ``feature_<j>`` columns), or with it (without them, when the classifier has a
    novelty model).
    """
    folder = os.fspath(folder)
    settings = {"images": None if images is None else os.fspath(images),
                "baselines": ",".join(baselines) if not isinstance(baselines, str) else baselines,
                "thumbnail": int(thumbnail), "label_column": str(label_column)}
    if not isinstance(result, (pd.DataFrame, dd.DataFrame)):
        raise DownlinkError(
            f"result: expected a pandas or Dask DataFrame, got {type(result).__name__}")
    staging = _stage_folder(folder)
    try:
        if isinstance(result, pd.DataFrame):
            index = _write_partition(result, staging, folder, settings)
        else:
            client = _active_client()
            if client is not None:
                _check_workers(client)
            meta = pd.DataFrame({c: pd.Series([], dtype=object if i < 3 else np.float64)
                                 for i, c in enumerate(_INDEX_COLUMNS)})
            index = result.map_partitions(_write_partition, staging, folder, settings,
                                          meta=meta).compute()
        index = index.sort_values("folder", kind="mergesort").reset_index(drop=True)
        index.to_csv(os.path.join(staging, _INDEX), index=False)
    except BaseException:
        import shutil
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _commit_folder(staging, folder, _INDEX)
    return index
