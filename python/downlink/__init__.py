"""Information-optimal selective downlink of rover images, from NumPy.

A traverse is a hidden Markov model (:class:`Hmm`) over an ordered sequence of images: a hidden
unit label per image and a noisy onboard classification. :func:`select` chooses the images to
send home that minimise the expected residual entropy (bits) of the labels left unseen, exactly;
:func:`evaluate` scores any subset on the same scale. :class:`TextureClassifier` turns images
into classifications (:func:`train_texture` trains one) and :func:`soft_evidence` their class
probabilities into likelihoods;
:func:`default_model` is the traverse model the command line's ``run`` uses;
:func:`fit_supervised` and :func:`baum_welch` estimate models, and :class:`CategoricalHMM` is an
estimator in hmmlearn's shape (``fit(X, lengths)``, ``predict``, ``score``...) with hmmlearn's
answers. :func:`plan_images` is the command line's ``run`` in one call: from a folder of images (and
a manifest) to a :class:`Plan`, written as plan.csv, plan.json and report.html byte for byte as
``run`` writes them. :func:`sweep` reruns the seed paper's simulation grid. :class:`UnitMap` reads the
geologists' unit map (GeoJSON): :func:`label_from_map` labels images from their positions,
:func:`map_probabilities` and :func:`map_state_probabilities` give each position's unit
probabilities, and ``map=`` in :func:`select`, :func:`evaluate` and :meth:`Hmm.posterior` enters
the map as evidence.

Names: ``n_states`` is a number of states, ``state_names`` their names, ``labels`` a sequence
of state indices; several sequences are given as a list of sequences or as hmmlearn's
``X, lengths``. Former keyword names (``states=``, ``symbols=``, ``d=``) still work for this
release, with a DeprecationWarning. Hmm, Posterior, Selection, Plan, BaumWelchResult,
TextureClassifier, UnitMap, MapLabels and CategoricalHMM pickle.

Long calls (select, evaluate, classify, baum_welch, CategoricalHMM.fit, plan_images, sweep,
train_texture) run
in a worker thread with the interpreter released: other Python threads run meanwhile, and
Ctrl-C raises KeyboardInterrupt at once (the abandoned work finishes in the background).

Everything is computed by the Rust library ``downlink`` (this package only converts arguments
and results); every error is raised as :class:`DownlinkError`, a :class:`ValueError` carrying
the library's one-line message.

Seed paper: D. R. Thompson, T. Smith and D. Wettergreen, "Information-optimal selective data
return for autonomous rover traverse science and survey", ICRA 2008.
"""

from ._downlink import (
    BaumWelchResult,
    ClassifyIter,
    DownlinkError,
    Hmm,
    MapLabels,
    Plan,
    Posterior,
    Selection,
    TextureClassifier,
    UnitMap,
    __version__,
    baum_welch,
    default_model,
    evaluate,
    fit_supervised,
    label_from_map,
    map_probabilities,
    map_state_probabilities,
    plan_images,
    select,
    soft_evidence,
    sweep,
    train_texture,
)
from ._estimator import CategoricalHMM, ConvergenceMonitor

__all__ = [
    "BaumWelchResult",
    "CategoricalHMM",
    "ClassifyIter",
    "ConvergenceMonitor",
    "DownlinkError",
    "Hmm",
    "MapLabels",
    "Plan",
    "Posterior",
    "Selection",
    "TextureClassifier",
    "UnitMap",
    "__version__",
    "baum_welch",
    "default_model",
    "evaluate",
    "fit_supervised",
    "label_from_map",
    "map_probabilities",
    "map_state_probabilities",
    "plan_images",
    "select",
    "soft_evidence",
    "sweep",
    "train_texture",
]
