"""System identification: NNARX predictors for the residual bank (the paper's Sec. III-A).

* :mod:`.regressors` -- tapped-delay-line regressors, orders (Table 2 as ``PAPER_ORDERS``)
* :mod:`.normalise` -- per-signal mean/std normalisation stored with each model
* :mod:`.mlp` -- the one-hidden-layer tanh MLP (torch, float64) and its analytic Jacobian
* :mod:`.lm` -- full-batch Levenberg-Marquardt with early stopping at the validation minimum
* :mod:`.train` -- ``fit_mlp`` (LM) and ``fit_arx`` (least-squares linear baseline)
* :mod:`.predictor` -- offline one-step / free-run prediction and the streaming predictor
* :mod:`.bank` -- fused evaluation of one predictor per output, single or batched streams
* :mod:`.selection` -- hidden-neuron x epoch sweep (Fig. 6, Table 1)
* :mod:`.io` -- pickle-free save/load with JSON metadata
* :mod:`.synthetic` -- known systems for tests and benchmarks
"""

from gt_fdi.ident.bank import BatchedPredictorBank, PredictorBank
from gt_fdi.ident.io import (
    ModelFileError,
    load_predictor,
    load_predictors,
    metadata_path,
    save_predictor,
    save_predictors,
)
from gt_fdi.ident.lm import LMConfig, LMResult, levenberg_marquardt
from gt_fdi.ident.mlp import MLP, mlp_forward_jacobian, n_params, nguyen_widrow_init, unflatten
from gt_fdi.ident.normalise import Normaliser
from gt_fdi.ident.predictor import (
    MODES,
    ARXPredictor,
    Kernel,
    MLPPredictor,
    NNARXPredictor,
    StreamingPredictor,
)
from gt_fdi.ident.regressors import (
    DEFAULT_INPUT_DELAY,
    PAPER_EPOCHS,
    PAPER_HIDDEN,
    PAPER_ORDERS,
    PAPER_TABLE1_MSE,
    NNARXOrders,
    build_regressors,
    regressor_layout,
)
from gt_fdi.ident.selection import SweepResult, neuron_sweep
from gt_fdi.ident.train import data_hash, fit_arx, fit_mlp, mse

__all__ = [
    "ARXPredictor",
    "BatchedPredictorBank",
    "DEFAULT_INPUT_DELAY",
    "Kernel",
    "LMConfig",
    "LMResult",
    "MLP",
    "MLPPredictor",
    "MODES",
    "ModelFileError",
    "NNARXOrders",
    "NNARXPredictor",
    "Normaliser",
    "PAPER_EPOCHS",
    "PAPER_HIDDEN",
    "PAPER_ORDERS",
    "PAPER_TABLE1_MSE",
    "PredictorBank",
    "StreamingPredictor",
    "SweepResult",
    "build_regressors",
    "data_hash",
    "fit_arx",
    "fit_mlp",
    "levenberg_marquardt",
    "load_predictor",
    "load_predictors",
    "metadata_path",
    "mlp_forward_jacobian",
    "mse",
    "n_params",
    "neuron_sweep",
    "nguyen_widrow_init",
    "regressor_layout",
    "save_predictor",
    "save_predictors",
    "unflatten",
]
