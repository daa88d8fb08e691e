"""Fitting models to measurements (layer 4): measured impacts and the contact model now;
slide trials (motion-capture logs, striker tracks) next.  The names are also exported
flat from :mod:`tapjax`."""

from .impact_data import (
    MIT_ELLIPSE as MIT_ELLIPSE,
    PUBLISHED_MODELS as PUBLISHED_MODELS,
    ImpactData as ImpactData,
    impact_data_from_arrays as impact_data_from_arrays,
    load_impact_dataset as load_impact_dataset,
)
from .impact_fit import (
    RESTITUTION_MODELS as RESTITUTION_MODELS,
    VARIANTS as VARIANTS,
    ImpactFit as ImpactFit,
    fit_impact_model as fit_impact_model,
    predict_impulses as predict_impulses,
    relative_impulse_error as relative_impulse_error,
)
