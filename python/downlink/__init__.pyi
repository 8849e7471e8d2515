"""Type stubs of the downlink package (the compiled module downlink._downlink)."""

import os
from typing import (
    Any,
    Dict,
    Iterable,
    Iterator,
    List,
    Literal,
    Mapping,
    Optional,
    Sequence,
    Tuple,
    Union,
)

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Ints = Union[Sequence[int], npt.NDArray[np.integer]]
_Labels = Union[Sequence[Union[int, str]], npt.NDArray[np.integer], npt.NDArray[np.str_]]
_Known = Union[Sequence[Union[int, str, None]], npt.NDArray[np.integer]]
_Floats1 = Union[Sequence[float], npt.NDArray[np.floating]]
_Floats2 = Union[Sequence[Sequence[float]], npt.NDArray[np.floating]]
_Sequences = Union[Sequence[Sequence[int]], Sequence[int], npt.NDArray[np.integer]]
_Image = Union[_Path, npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.floating]]
_Images = Union[_Image, Iterable[_Image]]
_Columns = Dict[str, Union[npt.NDArray[np.int64], npt.NDArray[np.uint64], npt.NDArray[np.float64],
                           npt.NDArray[np.str_]]]
_Positions = Union[Sequence[Sequence[float]], npt.NDArray[np.floating], npt.NDArray[np.integer]]
_Sigma = Union[float, Sequence[float], npt.NDArray[np.floating]]
_Trust = Union[float, Literal["auto"]]
_GeoJson = Union[str, bytes, bytearray, Mapping[str, Any], Any]

class DownlinkError(ValueError):
    """Raised for every invalid argument and every error of the library, with one line of text
    (the same message as the command line gives)."""

class Hmm:
    """A hidden Markov model over a traverse.

    `initial` (d,), `transition` (d, d, rows = from state) and `emission` (d, m, rows = state,
    columns = observed symbol; None for a model used with soft evidence only); every row sums to
    1 within 1e-6. `state_names` and `symbol_names` name them (default "0".."d-1" and
    "0".."m-1"; the former keywords `states=` and `symbols=` still work, with a
    DeprecationWarning). Raises DownlinkError for an invalid model. Pickles as its MODEL.toml
    text.
    """

    def __init__(
        self,
        initial: _Floats1,
        transition: _Floats2,
        emission: Optional[_Floats2],
        state_names: Optional[Sequence[str]] = None,
        symbol_names: Optional[Sequence[str]] = None,
    ) -> None: ...
    @staticmethod
    def symmetric(n_states: int, stay: float, accuracy: float) -> "Hmm":
        """The seed paper's symmetric model: `n_states` states named "0".."n_states-1" (and the
        same symbols), uniform start, stay with probability `stay`, classifier right with
        probability `accuracy` (the former keyword `d=` still works, with a
        DeprecationWarning)."""
    @staticmethod
    def load(path: _Path) -> "Hmm":
        """Reads a model file (MODEL.toml, the command line's --model format)."""
    @staticmethod
    def from_toml(text: str) -> "Hmm":
        """A model from MODEL.toml text (as to_toml gives); messages name it "model"."""
    @staticmethod
    def from_hmmlearn(model: object) -> "Hmm":
        """A fitted hmmlearn CategoricalHMM (startprob_, transmat_, emissionprob_), or a
        downlink.CategoricalHMM."""
    def save(self, path: _Path) -> None:
        """Writes the model as MODEL.toml (read back exactly by Hmm.load and the CLI)."""
    def to_toml(self) -> str:
        """The model as MODEL.toml text."""
    @property
    def initial(self) -> npt.NDArray[np.float64]:
        """Initial distribution, (d,) float64."""
    @property
    def transition(self) -> npt.NDArray[np.float64]:
        """Transition matrix, (d, d) float64, rows = from state."""
    @property
    def emission(self) -> Optional[npt.NDArray[np.float64]]:
        """Emission matrix, (d, m) float64 (rows = state, columns = symbol), or None."""
    @property
    def state_names(self) -> List[str]:
        """State names."""
    @property
    def symbol_names(self) -> List[str]:
        """Symbol names (empty without an emission matrix)."""
    @property
    def states(self) -> List[str]:
        """Deprecated name of state_names (a DeprecationWarning; it will be removed)."""
    @property
    def symbols(self) -> List[str]:
        """Deprecated name of symbol_names (a DeprecationWarning; it will be removed)."""
    @property
    def n_states(self) -> int:
        """Number of states d."""
    @property
    def n_symbols(self) -> int:
        """Number of symbols m (0 without an emission matrix)."""
    def posterior(
        self,
        obs: Optional[_Labels] = None,
        lik: Optional[_Floats2] = None,
        known: Optional[_Known] = None,
        map: Optional["UnitMap"] = None,
        positions: Optional[_Positions] = None,
        sigma: Optional[_Sigma] = None,
        map_trust: _Trust = 0.25,
    ) -> "Posterior":
        """Posterior marginals, Viterbi path, log-likelihood and entropies of a traverse: give
        `obs` (symbol indices or names, not a mix) or `lik` (T x d likelihoods P(image |
        state): a classifier's class probabilities go through soft_evidence first); `known`
        has T entries,
        -1 where unknown, else the known state index. With `map`, `positions` (T x 2, in the
        map's coordinates) and `sigma` (metres, a number or T), the map's evidence enters mixed
        with uniform by `map_trust` (a weight in [0, 1], or "auto"), as `downlink posterior
        --map` does."""
    def sample(
        self, length: int, seed: int = 0
    ) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Draws a traverse of `length` images (ChaCha8 seeded with `seed`, as the library and
        its benchmark harness do): (labels, obs), the state index and the symbol index of each
        image."""
    def __eq__(self, other: object) -> bool: ...

class Posterior:
    """What Hmm.posterior returns (pickles)."""

    @property
    def marginals(self) -> npt.NDArray[np.float64]:
        """P(X_t = x | evidence), (T, d) float64."""
    @property
    def viterbi(self) -> npt.NDArray[np.int64]:
        """The most probable state sequence, (T,) int64."""
    @property
    def log_likelihood(self) -> float:
        """ln P(evidence), nats."""
    @property
    def viterbi_log_joint(self) -> float:
        """ln P(viterbi path, evidence), nats."""
    @property
    def entropy_bits(self) -> npt.NDArray[np.float64]:
        """H(X_t | evidence) in bits, (T,) float64."""
    @property
    def map_trust(self) -> Optional[float]:
        """With a map: the trust weight its evidence entered with (fitted to the traverse for
        map_trust="auto"); None without a map."""

class Selection:
    """What select returns: the images to return, their score, and for "optimal" its
    certificate. Pickles (a round trip gives an equal Selection)."""

    def __eq__(self, other: object) -> bool: ...

    @property
    def selected(self) -> npt.NDArray[np.int64]:
        """The images to return, (k,) int64, 0-based, ascending."""
    @property
    def expected_residual_entropy_bits(self) -> float:
        """ER(selected) in bits."""
    @property
    def prior_residual_entropy_bits(self) -> float:
        """ER of returning nothing (sum of marginal entropies), bits."""
    @property
    def information_gain_bits(self) -> float:
        """prior_residual_entropy_bits - expected_residual_entropy_bits."""
    @property
    def method(self) -> str:
        """The method that chose them."""
    @property
    def exact(self) -> Optional[bool]:
        """For "optimal": whether the exact route chose them; None for other methods."""
    @property
    def lower_bound_bits(self) -> Optional[float]:
        """For "optimal": a proven lower bound on the optimal ER, bits."""
    @property
    def gap_bits(self) -> Optional[float]:
        """For "optimal": expected_residual_entropy_bits - lower_bound_bits."""
    @property
    def tolerance_bits(self) -> Optional[float]:
        """For "optimal": the gap accepted, bits (tolerance, or 1e-6 x the prior ER when
        tolerance is None); None for other methods."""
    @property
    def gap_above_tolerance(self) -> Optional[bool]:
        """For "optimal": whether the banded route ended with gap_bits above tolerance_bits (the
        subset is still within gap_bits of the optimum); None for other methods."""
    @property
    def band(self) -> Optional[int]:
        """For "optimal" on the banded route: the band half-width w; else None."""
    @property
    def band_stop(self) -> Optional[str]:
        """For "optimal" on the banded route: why the band stopped widening ("tolerance",
        "memory" or "stalled"); else None."""
    @property
    def exact_memory_bytes(self) -> Optional[int]:
        """For "optimal": the exact route's memory estimate in bytes (the "auto" route takes it
        when it is at most max_memory); else None."""
    @property
    def route_reason(self) -> Optional[str]:
        """For "optimal" on the banded route: why it was taken, one line ("requested", the exact
        table's memory above max_memory, or the cost table's limit); else None."""
    @property
    def map_trust(self) -> Optional[float]:
        """With a map: the trust weight its evidence entered with (fitted to the traverse for
        map_trust="auto"); None without a map."""

def select(
    hmm: Hmm,
    obs: Optional[_Labels] = None,
    lik: Optional[_Floats2] = None,
    budget: Optional[int] = None,
    cost_budget: Optional[int] = None,
    costs: Optional[_Ints] = None,
    method: str = "optimal",
    seed: int = 0,
    must: _Ints = (),
    must_not: _Ints = (),
    known: Optional[_Known] = None,
    route: str = "auto",
    max_memory: int = 2147483648,
    tolerance: Optional[float] = None,
    map: Optional["UnitMap"] = None,
    positions: Optional[_Positions] = None,
    sigma: Optional[_Sigma] = None,
    map_trust: _Trust = 0.25,
) -> Selection:
    """Chooses the images to return within `budget` images (or `cost_budget` with per-image
    integer `costs`), from `obs` (symbol indices or names, not a mix) or `lik` (T x d
    likelihoods P(image | state): a classifier's class probabilities go through soft_evidence
    first, or the training set's class balance is counted again at every image). Methods: "optimal" (exact), "periodic", "random", "uncertainty",
    "greedy". For "optimal", `route` "auto" takes the exact table when it fits `max_memory`
    bytes (2 GiB) and the certified banded route otherwise ("exact" and "banded" force one);
    `tolerance` bounds the banded route's gap in bits (default 1e-6 x the prior ER); the
    result's exact, lower_bound_bits, gap_bits, tolerance_bits, band and route_reason say what
    was proven and why that route. The work runs in another thread: Ctrl-C interrupts it.

    With `map` (a UnitMap), `positions` (T x 2, in the map's coordinates) and `sigma` (the
    localisation sigma in metres, a number or T), each image's unit probabilities on the map,
    mixed with uniform by `map_trust` (a weight W in [0, 1], or "auto": the weight the traverse
    supports, at most 0.95), multiply its evidence: the same subset and ER as `downlink select
    --map ... --map-trust W` on the same traverse. Every unit of the map must be a state of
    `hmm`."""

def evaluate(
    hmm: Hmm,
    subset: _Ints,
    obs: Optional[_Labels] = None,
    lik: Optional[_Floats2] = None,
    known: Optional[_Known] = None,
    map: Optional["UnitMap"] = None,
    positions: Optional[_Positions] = None,
    sigma: Optional[_Sigma] = None,
    map_trust: _Trust = 0.25,
) -> float:
    """ER(subset) in bits, with the map's evidence as in select when `map` is given."""

def fit_supervised(
    labels: _Sequences,
    obs: Optional[_Sequences] = None,
    n_states: Optional[int] = None,
    n_symbols: Optional[int] = None,
    pseudocount: float = 1.0,
    lengths: Optional[_Ints] = None,
) -> Hmm:
    """A model counted from labelled sequences: `labels` (state indices) and `obs` (symbol
    indices, or None for no emission matrix), a list of sequences (one per segment) or one flat
    sequence cut by `lengths` (hmmlearn's X, lengths); a pseudocount is added to every count.
    At most 2^26 matrix cells (d^2 + d m, the library's shared limit, refused before any
    allocation). The former keyword
    `states=` for `labels` still works, with a DeprecationWarning."""

class BaumWelchResult:
    """What baum_welch returns (pickles). Unpacking it as the former (hmm, log_likelihood)
    tuple, or indexing it, still works with a DeprecationWarning."""

    @property
    def hmm(self) -> Hmm:
        """The fitted model of the winning restart."""
    @property
    def log_likelihood(self) -> float:
        """ln P(obs | hmm) in nats, summed over the sequences."""
    @property
    def iterations(self) -> int:
        """EM re-estimations of the winning restart."""
    @property
    def converged(self) -> bool:
        """Whether the winning restart stopped on the tolerance rather than on max_iter."""
    @property
    def history(self) -> npt.NDArray[np.float64]:
        """Log-likelihood at the random start and after each re-estimation,
        (iterations + 1,)."""
    @property
    def restart_log_likelihoods(self) -> npt.NDArray[np.float64]:
        """Final log-likelihood of every restart, (restarts,)."""
    def __iter__(self) -> Iterator[Any]: ...
    def __getitem__(self, i: int) -> Any: ...
    def __eq__(self, other: object) -> bool: ...

def baum_welch(
    obs: _Sequences,
    n_states: int,
    restarts: int = 5,
    seed: int = 0,
    n_symbols: Optional[int] = None,
    max_iter: int = 500,
    tolerance: float = 1e-08,
    pseudocount: float = 0.0,
    lengths: Optional[_Ints] = None,
) -> BaumWelchResult:
    """Baum-Welch EM on unlabelled sequences (a list, or one flat sequence cut by `lengths`),
    `restarts` random starts from ChaCha8 seeded by `seed`. The library's limits apply, refused
    before any allocation: at most 64 states, 1,000 restarts, 100,000 iterations, 2^26 matrix
    cells and restarts x max_iter x images x states^2 of 3e9."""

def default_model() -> Hmm:
    """The traverse model `downlink run` uses when no --model is given (AI4Mars Navcam:
    states and symbols bedrock, sand, soil, the classes of TextureClassifier.default())."""

def soft_evidence(probabilities: _Floats2, frequencies: _Floats1) -> npt.NDArray[np.float64]:
    """Likelihoods (T, d) for `lik` from a classifier's class probabilities (T, d) and the
    classes' training frequencies (d,) (TextureClassifier.class_frequencies):
    max(p, 1e-6) / frequency, proportional to P(image | class) by Bayes' rule. Raw
    probabilities given as `lik` would count the training set's class balance again at every
    image."""

class TextureClassifier:
    """The onboard texture classifier (MR8, textons, SVM); pickles as its classifier.json."""

    @staticmethod
    def default() -> "TextureClassifier":
        """The classifier that ships with downlink (AI4Mars Navcam: bedrock, sand, soil)."""
    @staticmethod
    def load(path: _Path) -> "TextureClassifier":
        """Reads a classifier.json."""
    @staticmethod
    def from_json(text: str) -> "TextureClassifier":
        """A classifier from classifier.json text (as to_json gives)."""
    def to_json(self) -> str:
        """The classifier as classifier.json text."""
    @property
    def classes(self) -> List[str]:
        """Class names, the order of the probability columns."""
    @property
    def emission(self) -> npt.NDArray[np.float64]:
        """Cross-validated confusion P(predicted | true), (c, c) float64."""
    @property
    def class_frequencies(self) -> npt.NDArray[np.float64]:
        """The classes' frequencies among the training images, (c,): soft_evidence's
        `frequencies`."""
    @property
    def accuracy(self) -> float:
        """Cross-validated accuracy."""
    @property
    def search(self) -> List[Dict[str, Any]]:
        """Every configuration the model search tried, in order: dicts with `descriptors`,
        `textons` (0 without), `normalisation`, `kernel`, `c`, `gamma`, `cv_accuracy`."""
    @property
    def feature_names(self) -> list[str]:
        """The names of the feature vector's entries, in order (what the novelty explanations
        name, and the ``feature_<j>`` columns of ``downlink.dask.classify_archive``)."""
    @property
    def descriptors(self) -> str:
        """The descriptor families, e.g. "textons+lbp+grey+glcm (64 textons, hellinger)"."""
    def classify(
        self, images: _Images, batch_size: int = 64
    ) -> Tuple[List[str], npt.NDArray[np.float64]]:
        """(labels, probabilities (n, c)) of one image or any iterable of them (list,
        generator): paths (regular files only: a FIFO or device is refused before opening),
        2-D grey arrays or (height, width, 3) RGB arrays (converted to grey by ITU-R BT.601
        luma), uint8 0-255, uint16 or float 0-1, at most 4,194,304 pixels (refused before
        any copy). Read `batch_size` images at a time: memory holds one batch."""
    def classify_iter(self, images: _Images, batch_size: int = 64) -> "ClassifyIter":
        """The same as classify, lazily: yields (label, probabilities (c,)) per image, in input
        order, reading `batch_size` images at a time."""

class ClassifyIter:
    """The iterator classify_iter returns: (label, probabilities) per image."""

    def __iter__(self) -> "ClassifyIter": ...
    def __next__(self) -> Tuple[str, npt.NDArray[np.float64]]: ...

class Plan:
    """A downlink plan: what plan_images decided about a traverse and everything the report
    shows (per image: classification, posterior, entropies before and after the return, the
    send order). write(folder) writes plan.csv, plan.json and report.html as `downlink run`
    does; Plan.from_json reads plan.json back. Pickles as its JSON."""

    @staticmethod
    def from_json(text: str) -> "Plan":
        """A plan from plan.json text, every field checked (messages name it "plan.json")."""
    def to_json(self) -> str:
        """plan.json text (byte for byte what `downlink run` writes for the same inputs)."""
    def to_csv(self) -> str:
        """plan.csv text, one row per image."""
    def render_report(self) -> str:
        """report.html: the ground report as one self-contained HTML page."""
    def write(self, folder: _Path) -> None:
        """Writes plan.csv, plan.json and report.html into `folder` (created if needed), all or
        nothing, as `downlink run --out` does; other files there are kept."""
    @property
    def selected(self) -> npt.NDArray[np.int64]:
        """The returned images, (k,) int64, 0-based, ascending."""
    @property
    def selected_files(self) -> List[str]:
        """Their files."""
    @property
    def novelty(self) -> Optional[npt.NDArray[np.float64]]:
        """Each image's novelty percentile (T,) among the training images' out-of-fold
        scores; None when the classifier has no novelty model."""
    @property
    def novelty_features(self) -> Optional[List[str]]:
        """Why each image is novel: its residual's largest features, one line per image."""
    @property
    def novel(self) -> npt.NDArray[np.int64]:
        """The returned images picked for their novelty, (r,) int64, ascending."""
    @property
    def files(self) -> List[str]:
        """Every planned image's file, in traverse order (skipped images left out)."""
    @property
    def state_names(self) -> List[str]:
        """The states (the classifier's classes), in column order."""
    @property
    def method(self) -> str:
        """The method whose subset is returned."""
    @property
    def budget(self) -> int:
        """A number of images, or a total in the unit of budget_unit."""
    @property
    def budget_unit(self) -> str:
        """"images", or the cost column of a cost budget."""
    @property
    def expected_residual_entropy_bits(self) -> float:
        """ER(selected) in bits."""
    @property
    def prior_residual_entropy_bits(self) -> float:
        """ER of returning nothing, bits."""
    @property
    def information_gain_bits(self) -> float:
        """prior_residual_entropy_bits - expected_residual_entropy_bits."""
    @property
    def log_likelihood(self) -> float:
        """ln P(classifications) under the model, nats."""
    @property
    def classification(self) -> List[str]:
        """The onboard classification of each image."""
    @property
    def class_probabilities(self) -> npt.NDArray[np.float64]:
        """The classifier's class probabilities, (T, d) (NaN where it gave none)."""
    @property
    def posterior(self) -> npt.NDArray[np.float64]:
        """Posterior marginals P(X_t | all classifications), (T, d)."""
    @property
    def viterbi(self) -> npt.NDArray[np.int64]:
        """The Viterbi state of each image, (T,)."""
    @property
    def entropy_before_bits(self) -> npt.NDArray[np.float64]:
        """H(X_t | classifications) before the return, bits, (T,)."""
    @property
    def entropy_after_bits(self) -> npt.NDArray[np.float64]:
        """Expected H(X_t) after the return, bits, (T,) (0 for a returned image)."""
    @property
    def send_order(self) -> npt.NDArray[np.int64]:
        """The returned images in the order to send them (first = most informative)."""
    @property
    def send_reasons(self) -> List[Optional[str]]:
        """Why each image of send_order was chosen, one line each, in that order."""
    @property
    def skipped_images(self) -> List[Tuple[str, str]]:
        """(file, error) of every image left out as unreadable (skip_bad_images=True)."""
    @property
    def comparison(self) -> Dict[str, float]:
        """ER in bits of the chosen method (first) and each baseline, by method name."""
    @property
    def classification_accuracy(self) -> Optional[float]:
        """Fraction classified as their true state, when the manifest has the labels."""
    @property
    def viterbi_accuracy(self) -> Optional[float]:
        """Fraction whose Viterbi state is the truth, when the manifest has the labels."""
    @property
    def inputs(self) -> List[Tuple[str, str]]:
        """The inputs and their provenance, in order: (name, value) pairs."""
    @property
    def title(self) -> str:
        """The report's title."""
    def __len__(self) -> int:
        """Number of planned images."""
    def __eq__(self, other: object) -> bool: ...

def plan_images(
    images: _Path,
    budget: Optional[int] = None,
    cost_budget: Optional[int] = None,
    *,
    manifest: Optional[_Path] = None,
    cost_column: str = "cost",
    classifier: Optional[Union["TextureClassifier", _Path]] = None,
    model: Optional[Union[Hmm, _Path]] = None,
    evidence: Literal["soft", "hard"] = "soft",
    method: str = "optimal",
    baselines: Union[str, Sequence[str]] = ("periodic", "random"),
    seed: int = 0,
    must: _Ints = (),
    must_not: _Ints = (),
    label_column: str = "label",
    segment_column: Optional[str] = None,
    adapt_transitions: bool = False,
    prior_strength: float = 100.0,
    skip_bad_images: bool = False,
    thumbnail: int = 96,
    map: Optional["UnitMap"] = None,
    map_trust: _Trust = 0.25,
    position_columns: Optional[Tuple[str, str]] = None,
    sigma_column: Optional[str] = None,
    position_sigma: Optional[float] = None,
    novelty_budget: float = 0.0,
    novel_evidence_above: Optional[float] = None,
    out: Optional[_Path] = None,
) -> Plan:
    """From a folder of traverse images to a Plan, as `downlink run` does (the same library
    call, defaults and plan.json): the images of `manifest` (a CSV in traverse order: `file`
    relative to `images`; optional `known`, `label_column`, a cost column, positions), or every
    image of the folder in file-name order, classified by `classifier` (None: the built-in one)
    into `evidence` for `model` (None: the built-in one); `method` chooses `budget` images or
    at most `cost_budget` of `cost_column`, `baselines` scored beside it. With `map` (a
    UnitMap), the map's evidence enters at the manifest's positions with `position_sigma` or
    `sigma_column`, weighted by `map_trust`. With `out`, also writes plan.csv, plan.json and
    report.html there. Ctrl-C interrupts it."""

def train_texture(
    images: Sequence[_Path],
    labels: Sequence[str],
    groups: Optional[Sequence[str]] = None,
    *,
    preset: Literal["descriptors", "textons", "seed"] = "descriptors",
    descriptors: Optional[Sequence[str]] = None,
    folds: int = 10,
    seed: int = 0,
    crop: str = "bottom:0.5",
    texton_images: int = 200,
) -> "TextureClassifier":
    """Trains a texture classifier from labelled image files by the model search of `downlink
    texture train` (the same library call, so the same classifier for the same arguments):
    `images` are paths, `labels` their classes (the classes are the sorted distinct labels),
    `groups` the values kept together in one fold (e.g. each image's site). `preset` is
    "descriptors" (every combination of textons, LBP, grey-level and co-occurrence statistics),
    "textons" (the texton search) or "seed" (the seed paper's classifier); `descriptors` lists
    the sets to try instead of the preset's. The call can take minutes (Ctrl-C stops it)."""

def sweep(
    length: int = 30,
    budget: int = 6,
    switch: Optional[Union[float, _Floats1]] = None,
    error: Optional[Union[float, _Floats1]] = None,
    trials: int = 200,
    seed: int = 1,
    methods: Sequence[str] = ("optimal", "periodic"),
    n_states: int = 2,
    assume_switch: Optional[float] = None,
    assume_error: Optional[float] = None,
    as_frame: bool = False,
) -> Union[_Columns, Any]:
    """The seed paper's Fig. 5 sweep: a dict of NumPy arrays, the columns of sweep.csv typed
    from the rows (int64 counts, uint64 seed, float64 measures, str methods), or a pandas
    DataFrame with `as_frame=True`. The former keyword `states=` for `n_states` still works,
    with a DeprecationWarning."""

class UnitMap:
    """A geologists' unit map (pickles as its GeoJSON and reading parameters): a GeoJSON FeatureCollection of Polygon and MultiPolygon features
    (holes allowed) whose string property `unit_property` names the unit, every polygon checked
    when read (closed rings, validity, finite and in-range coordinates).

    Where features overlap, the first feature in file order that holds a point gives its unit;
    polygons are closed (a point on a ring is held, at boundary distance 0). `crs` is "planar"
    (metres) or "lonlat" (degrees on a sphere of `body_radius_m`, Mars by default, projected
    azimuthally about the positions placed on it). Raises DownlinkError with the command
    line's one-line message (file, 0-based feature index, member) for a malformed map.
    """

    @staticmethod
    def load(
        path: _Path,
        unit_property: str = "unit",
        crs: Literal["planar", "lonlat"] = "planar",
        body_radius_m: float = 3396190.0,
    ) -> "UnitMap":
        """Reads a GeoJSON map file (at most 256 MiB), as the command line's --map does."""
    @staticmethod
    def from_geojson(
        geojson: _GeoJson,
        unit_property: str = "unit",
        crs: Literal["planar", "lonlat"] = "planar",
        body_radius_m: float = 3396190.0,
    ) -> "UnitMap":
        """A map from GeoJSON text (str or bytes) or a GeoJSON mapping (a dict, or an object
        with __geo_interface__); messages name it "geojson"."""
    @property
    def units(self) -> List[str]:
        """Unit names in order of first appearance in the file: the columns of
        map_probabilities."""
    @property
    def crs(self) -> Literal["planar", "lonlat"]:
        """The coordinates of the map and of positions placed on it."""
    @property
    def unit_property(self) -> str:
        """The feature property that names the unit."""
    @property
    def body_radius_m(self) -> float:
        """Radius of the sphere for a lon/lat map, metres."""
    @property
    def file(self) -> str:
        """The name of the map in messages: the path it was read from, or "geojson"."""
    def __len__(self) -> int:
        """Number of features."""
    def __eq__(self, other: object) -> bool: ...

class MapLabels:
    """What label_from_map returns (one entry per image, in image order; pickles)."""

    @property
    def unit(self) -> List[Optional[str]]:
        """The unit at each position by the first-feature rule (None outside every polygon)."""
    @property
    def boundary_distance_m(self) -> npt.NDArray[np.float64]:
        """Distance in metres to the nearest polygon edge of any feature (holes and the map's
        outer edges included), (n,) float64; 0 on a boundary."""
    @property
    def label_probability(self) -> npt.NDArray[np.float64]:
        """Gaussian mass of the unit's region under N(position, sigma^2 I) (outside every
        polygon: the mass outside every polygon), (n,) float64."""
    @property
    def label(self) -> List[Optional[str]]:
        """The unit where boundary_distance_m >= margin x sigma, else None."""
    @property
    def labelled(self) -> int:
        """Images with a label."""
    @property
    def ambiguous(self) -> int:
        """Images inside a unit but closer than margin x sigma to a boundary."""
    @property
    def outside(self) -> int:
        """Images outside every polygon."""
    @property
    def margin(self) -> float:
        """The margin in sigmas the labels were made with."""
    def __len__(self) -> int:
        """Number of images."""

def label_from_map(
    map: UnitMap, positions: _Positions, sigma: _Sigma, margin: float = 2.0
) -> MapLabels:
    """Labels every image from the map, as `downlink label-from-map` does: the unit at its
    position, its distance to the nearest boundary, the probability that the unit is right
    under N(position, sigma^2 I), and the unit as a label where the position is at least
    `margin` sigmas from every boundary. `positions` is an (n, 2) array in the map's
    coordinates (planar metres, or lon/lat degrees), `sigma` the localisation sigma in metres
    (a number, or one per image)."""

def map_probabilities(
    map: UnitMap, positions: _Positions, sigma: _Sigma
) -> npt.NDArray[np.float64]:
    """The probability of every unit at each position under N(position, sigma^2 I): an
    (n, len(map.units) + 1) float64 array, columns in map.units order and last the probability
    of falling outside every polygon; rows sum to 1."""

def map_state_probabilities(
    map: UnitMap, positions: _Positions, sigma: _Sigma, state_names: Union[Sequence[str], Hmm]
) -> npt.NDArray[np.float64]:
    """The map's evidence about a model's states at each position, p_t(x) = P_map(unit x) +
    P_map(outside) / d: an (n, d) float64 array, columns in the order of `state_names` (state
    names, or an Hmm's); rows sum to 1. Every unit of the map must be a state. The former
    keyword `states=` still works, with a DeprecationWarning."""

class ConvergenceMonitor:
    """How EM went, as hmmlearn's ConvergenceMonitor: `history` (log-likelihood per
    iteration), `iter` (iterations made), `converged`."""

    tol: float
    n_iter: int
    verbose: bool
    history: Any
    iter: int

    def __init__(self, tol: float, n_iter: int, verbose: bool) -> None: ...
    def report(self, log_prob: float) -> None:
        """Records the log-likelihood of one iteration."""
    @property
    def converged(self) -> bool:
        """Whether EM stopped: n_iter iterations made, or the last gain below tol."""

_X = Union[npt.NDArray[np.integer], Sequence[Sequence[int]], Sequence[int]]

class CategoricalHMM:
    """An HMM with categorical emissions in hmmlearn's shape: the constructor, fit, predict,
    predict_proba, score, score_samples, decode and sample of hmmlearn.hmm.CategoricalHMM
    with its answers (X an (n_samples, 1) int array, lengths the sequences' lengths), on the
    library's forward-backward, Viterbi and E-step. Errors are DownlinkError."""

    n_components: int
    n_features: Optional[int]
    startprob_: npt.NDArray[np.float64]
    transmat_: npt.NDArray[np.float64]
    emissionprob_: npt.NDArray[np.float64]
    monitor_: ConvergenceMonitor

    def __init__(
        self,
        n_components: int = 1,
        startprob_prior: Union[float, _Floats1] = 1.0,
        transmat_prior: Union[float, _Floats2] = 1.0,
        *,
        emissionprob_prior: Union[float, _Floats2] = 1.0,
        n_features: Optional[int] = None,
        algorithm: Literal["viterbi", "map"] = "viterbi",
        random_state: Union[None, int, np.random.RandomState] = None,
        n_iter: int = 10,
        tol: float = 1e-2,
        verbose: bool = False,
        params: str = "ste",
        init_params: str = "ste",
        implementation: Literal["log", "scaling"] = "log",
    ) -> None: ...
    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """The constructor's parameters (scikit-learn's protocol)."""
    def set_params(self, **params: Any) -> "CategoricalHMM":
        """Sets constructor parameters; returns self."""
    def score_samples(
        self, X: _X, lengths: Optional[_Ints] = None
    ) -> Tuple[float, npt.NDArray[np.float64]]:
        """(ln P(X), state posteriors (n_samples, n_components))."""
    def score(self, X: _X, lengths: Optional[_Ints] = None) -> float:
        """ln P(X) in nats, summed over the sequences."""
    def decode(
        self, X: _X, lengths: Optional[_Ints] = None, algorithm: Optional[str] = None
    ) -> Tuple[float, npt.NDArray[np.int64]]:
        """(log_prob, states) by "viterbi" or "map" (default: the estimator's algorithm)."""
    def predict(self, X: _X, lengths: Optional[_Ints] = None) -> npt.NDArray[np.int64]:
        """The decoded state of every sample."""
    def predict_proba(self, X: _X, lengths: Optional[_Ints] = None) -> npt.NDArray[np.float64]:
        """State posteriors, (n_samples, n_components)."""
    def sample(
        self,
        n_samples: int = 1,
        random_state: Union[None, int, np.random.RandomState] = None,
        currstate: Optional[int] = None,
    ) -> Tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """(X (n_samples, 1), states), drawn as hmmlearn draws them."""
    def fit(self, X: _X, lengths: Optional[_Ints] = None) -> "CategoricalHMM":
        """Baum-Welch from init_params' starting point, hmmlearn's stopping rule; self."""
    def get_stationary_distribution(self) -> npt.NDArray[np.float64]:
        """The stationary distribution of the states (left eigenvector of transmat_)."""
    def aic(self, X: _X, lengths: Optional[_Ints] = None) -> float:
        """Akaike's criterion."""
    def bic(self, X: _X, lengths: Optional[_Ints] = None) -> float:
        """Schwarz's criterion."""
    @classmethod
    def from_hmmlearn(cls, model: object) -> "CategoricalHMM":
        """The same estimator from an hmmlearn CategoricalHMM."""
    def to_hmmlearn(self) -> Any:
        """The same estimator as an hmmlearn CategoricalHMM (needs hmmlearn)."""
    def to_hmm(
        self, state_names: Optional[Sequence[str]] = None,
        symbol_names: Optional[Sequence[str]] = None
    ) -> Hmm:
        """The model as a downlink.Hmm (for select, evaluate, posterior)."""
