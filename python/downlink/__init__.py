"""Information-optimal selective downlink of rover images, from NumPy.

A traverse is a hidden Markov model (:class:`Hmm`) over an ordered sequence of images: a hidden
unit label per image and a noisy onboard classification. :func:`select` chooses the images to
send home that minimise the expected residual entropy (bits) of the labels left unseen, exactly;
:func:`evaluate` scores any subset on the same scale. :class:`TextureClassifier` turns images
into classifications, :func:`fit_supervised` and :func:`baum_welch` estimate models, and
:func:`sweep` reruns the seed paper's simulation grid. :class:`UnitMap` reads the geologists'
unit map (GeoJSON): :func:`label_from_map` labels images from their positions,
:func:`map_probabilities` and :func:`map_state_probabilities` give each position's unit
probabilities, and ``map=`` in :func:`select`, :func:`evaluate` and :meth:`Hmm.posterior` enters
the map as evidence.

Everything is computed by the Rust library ``downlink`` (this package only converts arguments
and results); every error is raised as :class:`DownlinkError`, a :class:`ValueError` carrying
the library's one-line message.

Seed paper: D. R. Thompson, T. Smith and D. Wettergreen, "Information-optimal selective data
return for autonomous rover traverse science and survey", ICRA 2008.
"""

from ._downlink import (
    DownlinkError,
    Hmm,
    MapLabels,
    Posterior,
    Selection,
    TextureClassifier,
    UnitMap,
    __version__,
    baum_welch,
    evaluate,
    fit_supervised,
    label_from_map,
    map_probabilities,
    map_state_probabilities,
    select,
    sweep,
)

__all__ = [
    "DownlinkError",
    "Hmm",
    "MapLabels",
    "Posterior",
    "Selection",
    "TextureClassifier",
    "UnitMap",
    "__version__",
    "baum_welch",
    "evaluate",
    "fit_supervised",
    "label_from_map",
    "map_probabilities",
    "map_state_probabilities",
    "select",
    "sweep",
]
