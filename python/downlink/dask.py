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
from ._downlink import _residual_entropies

__all__ = ["classify_archive", "plan_traverses"]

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


def _block_frame(paths, labels, probs, errors, novelty, classes, start, on_error):
    """One partition: the rows of `paths`, index start..start+len-1; `novelty` None (no
    novelty model) or a (percentile, score, explanation) or None per image."""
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
    if on_error == "record":
        data["error"] = pd.Series(errors, dtype=object)
    frame = pd.DataFrame(data)
    frame.index = pd.RangeIndex(start, start + len(paths))
    return frame


def _classify_block(paths, classifier, on_error, start, novelty):
    """Classifies one partition's images (a task; `classifier` arrives once per worker) by
    the library call of `texture classify`."""
    classes = classifier.classes
    n, c = len(paths), len(classes)
    labels = [None] * n
    probs = np.full((n, c), np.nan)
    errors = [None] * n
    found = [None] * n
    try:
        index, p, found = classifier._analyse(paths)
        labels, probs = [classes[i] for i in index], np.asarray(p, dtype=np.float64).reshape(n, c)
    except DownlinkError:
        if on_error == "raise":
            raise
        # One image at a time, to find the bad ones: the same call per image, so the good ones
        # get the answers the block would have given.
        found = [None] * n
        for i, path in enumerate(paths):
            try:
                index, p, one = classifier._analyse([path])
            except DownlinkError as e:
                errors[i] = str(e)
                continue
            labels[i], probs[i], found[i] = classes[index[0]], p[0], one[0]
    return _block_frame(paths, labels, probs, errors, found if novelty else None, classes,
                        start, on_error)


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


def _classifier_token(classifier):
    return hashlib.sha256(classifier.to_json().encode()).hexdigest()[:32]


def classify_archive(paths, classifier=None, *, blocksize=64, on_error="raise"):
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

    Returns
    -------
    dask.dataframe.DataFrame
        Columns ``path``, ``predicted``, ``p_<class>`` per class in the classifier's order,
        then, when the classifier has a novelty model (the built-in one has), ``novelty`` (the
        percentile among the training images' scores), ``novelty_score`` and
        ``novelty_features`` (the columns of ``downlink texture classify``, with ``path`` for
        its ``file``), and ``error`` with ``on_error="record"``; index 0..n-1 with known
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
                        classes, 0, on_error)
    if not paths:
        return dd.from_pandas(meta, npartitions=1)
    token = _classifier_token(clf)
    client = _active_client()
    if client is not None:
        # Keyed by the classifier's content: a second archive with the same one reuses it.
        shipped = client.scatter(clf, broadcast=True, hash=True)
    else:
        shipped = dask.delayed(clf, name=f"downlink-classifier-{token}")
    starts = list(range(0, len(paths), blocksize))
    parts = []
    for s in starts:
        block = paths[s:s + blocksize]
        key = dask.base.tokenize(token, block, s, on_error)
        parts.append(dask.delayed(_classify_block, pure=True)(
            block, shipped, on_error, s, novelty, dask_key_name=f"downlink-classify-{key}"))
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


def _traverse_order(rows):
    """Positions of one traverse's rows in traverse order: `order` ascending, ties by index
    (then position, for an index whose values do not compare), so the order does not depend on
    how the rows were partitioned."""
    try:
        return rows.sort_values(["order", "index", "pos"], kind="mergesort")["pos"].to_numpy()
    except TypeError:
        return rows.sort_values(["order", "pos"], kind="mergesort")["pos"].to_numpy()


def _plan_frame(frame, spec):
    """Plans every traverse of a pandas frame; rows in the frame's order, the new columns
    appended."""
    by, order = spec["by"], spec["order"]
    new = {c: np.empty(len(frame), dtype=bool if c == "selected" else np.float64)
           for c in spec["columns"]}
    if len(frame):
        pos = np.arange(len(frame))
        keys = frame[_columns(by)].reset_index(drop=True)
        if keys.isna().any().any():
            raise DownlinkError(f"column {by!r} has a missing traverse name")
        ordering = pd.DataFrame({"order": frame[order].to_numpy(),
                                 "index": frame.index.to_numpy(), "pos": pos})
        if ordering["order"].isna().any():
            raise DownlinkError(f"column {order!r} has a missing value")
        for key, rows in keys.groupby(_columns(by), sort=True).indices.items():
            at = _traverse_order(ordering.iloc[rows])
            got = _plan_one(frame.iloc[at], key, spec)
            for c, v in got.items():
                new[c][at] = v
    out = frame.copy()
    for c in spec["columns"]:
        out[c] = new[c]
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
        sum of its ``entropy_after_bits`` up to rounding, on each of its rows). A pandas frame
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
    meta = _plan_meta(frame._meta, states)
    # The task-based shuffle runs on every scheduler (a frame of one row per image is small).
    shuffled = frame.shuffle(on=_columns(by), **{_SHUFFLE_METHOD: "tasks"})
    return shuffled.map_partitions(_plan_frame, spec, meta=meta)
