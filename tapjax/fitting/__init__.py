"""Fitting models to measurements (layer 4): measured impacts and the contact model;
logged slide trials (the trial-log format, motion-capture markers, striker tracks) and
trajectory-level fits of mu, e, the torque scale and the support distribution; the
thesis's own procedure and its summary-level fits as baselines.  The names are also
exported flat from :mod:`tapjax`."""

from .impact_data import (
    MIT_ELLIPSE as MIT_ELLIPSE,
    PUBLISHED_MODELS as PUBLISHED_MODELS,
    ImpactData as ImpactData,
    impact_data_from_arrays as impact_data_from_arrays,
    load_impact_dataset as load_impact_dataset,
    shared_data_path as shared_data_path,
)
from .impact_fit import (
    RESTITUTION_MODELS as RESTITUTION_MODELS,
    VARIANTS as VARIANTS,
    ImpactFit as ImpactFit,
    fit_impact_model as fit_impact_model,
    predict_impulses as predict_impulses,
    relative_impulse_error as relative_impulse_error,
)
from .trials import TRIAL_FORMAT as TRIAL_FORMAT, Trial as Trial, TrialLogError as TrialLogError, TrialSet as TrialSet
from .trial_log import (
    body_from_spec as body_from_spec,
    body_spec as body_spec,
    load_trials as load_trials,
    markers_from_pose as markers_from_pose,
    pose_from_markers as pose_from_markers,
    save_trials as save_trials,
    striker_from_spec as striker_from_spec,
    striker_spec as striker_spec,
)
from .simulate import simulate_trials as simulate_trials
from .thesis_procedure import (
    ThesisEstimate as ThesisEstimate,
    thesis_estimates as thesis_estimates,
    velocity_profiles as velocity_profiles,
)
from .summary_fit import SummaryFit as SummaryFit, fit_summary as fit_summary
from .slide_fit import (
    FIT_METHODS as FIT_METHODS,
    FIT_PARAMS as FIT_PARAMS,
    Identifiability as Identifiability,
    SlideFit as SlideFit,
    compare_fits as compare_fits,
    fit_slides as fit_slides,
)
