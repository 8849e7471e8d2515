"""Type stubs of downlink.dask (archive-scale classification and planning on Dask)."""

import os
from typing import Any, Literal, Optional, Sequence, TypeVar, Union

import dask.dataframe as dd
import pandas as pd

from downlink import Hmm, TextureClassifier

_Path = Union[str, "os.PathLike[str]"]
_Frame = TypeVar("_Frame", pd.DataFrame, dd.DataFrame)

def classify_archive(
    paths: Sequence[_Path],
    classifier: Optional[Union[TextureClassifier, _Path]] = None,
    *,
    blocksize: int = 64,
    on_error: Literal["raise", "record"] = "raise",
    features: bool = False,
) -> dd.DataFrame:
    """Classifies images as a lazy Dask DataFrame, one row per image in input order (index
    0..n-1, known divisions, `blocksize` images per partition): columns `path`, `predicted`,
    `p_<class>` per class in the classifier's order, and with a novelty model (the built-in
    classifier has one) `novelty` (percentile), `novelty_score`, `novelty_features`: those of
    `downlink texture classify`, by the same library call. With on_error="record" an `error`
    column (the library's message; None when the image was
    classified; that row's predicted None, probabilities and novelty NaN). With features=True
    the columns `feature_0`... `feature_<f-1>` (TextureClassifier.feature_names), which
    write_plans uses. on_error="raise" fails the
    computation with DownlinkError naming the file. `classifier` None is
    TextureClassifier.default(); a path is loaded. The classifier is shipped to each worker
    once (scattered with broadcast=True when a distributed Client is active, else one graph key
    every partition depends on; a frame built under a Client is computed on it). The answers do not depend on `blocksize` or the number of
    workers; time is linear in the number of images."""

def plan_traverses(
    frame: _Frame,
    by: Union[str, Sequence[str]] = "traverse",
    order: str = "sclk",
    budget: Optional[int] = None,
    cost_budget: Optional[int] = None,
    cost_column: Optional[str] = None,
    model: Optional[Union[Hmm, _Path]] = None,
    evidence: Literal["soft", "hard"] = "soft",
    *,
    classifier: Optional[Union[TextureClassifier, _Path]] = None,
    **select_options: Any,
) -> _Frame:
    """Plans every traverse of a pandas or Dask frame of classified images (rows grouped by
    `by`, each traverse in ascending `order`, ties by index) with downlink.select: `budget`
    images, or `cost_budget` of the integer `cost_column` (None: "cost"), exactly one of the
    two. `model` None is default_model(). Evidence "soft": the `p_<state>` columns through
    soft_evidence with `classifier`'s class_frequencies (None: the built-in classifier);
    "hard": the `predicted` labels as observations. Rows without probabilities or label are
    uniform evidence. `select_options` go to select for every traverse (method="optimal",
    seed=0, route="auto", max_memory=2147483648, tolerance=None). Returns the same kind of
    frame with the input's columns and index plus `selected` (bool), `posterior_<state>`,
    `entropy_before_bits`, `entropy_after_bits` (0 for a selected image) and
    `expected_residual_entropy_bits` (the traverse's ER, on each of its rows); a pandas frame
    keeps its row order, a Dask one is shuffled by `by` (sort by index after computing). A
    traverse with fewer images than `budget` is returned whole, every image selected, with a
    UserWarning naming it. A missing column raises DownlinkError naming it; a library error
    on a traverse, naming the traverse. Answers do not depend on the partitioning. The options
    are kept in the frame's attrs["downlink"] for write_plans."""

def write_plans(
    result: Union[pd.DataFrame, dd.DataFrame],
    folder: _Path,
    *,
    images: Optional[_Path] = None,
    baselines: Sequence[str] = ("periodic", "random"),
    thumbnail: int = 96,
    label_column: str = "label",
) -> pd.DataFrame:
    """Writes, for every traverse of a frame plan_traverses returned, folder/<name>/ with
    manifest.csv (`file` relative to `images`, None: the traverse's deepest common folder;
    then the frame's own columns) and plan.csv, plan.json, report.html: those `downlink run
    --images IMAGES --manifest folder/<name>/manifest.csv` writes with the same options, byte
    for byte, from the frame's classifications (the `feature_<j>` columns; without them the
    images are classified again). The selection is checked against the frame's. The folder
    (absent, empty, or an earlier write_plans output holding index.csv) is staged beside and
    replaced as a whole; on Dask the workers stage the plans (a shared file system). Returns
    the index written as index.csv: traverse, folder, images_folder, images, selected,
    expected_residual_entropy_bits, prior_residual_entropy_bits. A frame without the options
    of plan_traverses, an image not classified, or two traverses sharing a folder name raise
    DownlinkError naming them, and nothing is written."""
