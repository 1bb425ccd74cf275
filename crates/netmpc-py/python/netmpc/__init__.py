"""netmpc: robust MPC for networked control systems, from Python.

A thin layer over the Rust crates (the native module ``netmpc._native``): models are
checked by the model-file parser, designs made and verified by netmpc-design, runs and
campaigns done by netmpc-sim, with the same seeds and results as the ``netmpc`` CLI.
Long work releases the GIL. See the README's Python section and docs/python.md.
"""
from . import _native
from ._api import (Model, Design, SimResult, CampaignResult, CompareResult, load_model,
                   load_design, design, simulate, campaign, compare)
from .errors import (NetmpcError, ModelError, ScenarioError, DesignError, DesignFileError,
                     RunError)

__version__ = _native.__version__

__all__ = [
    "Model", "Design", "SimResult", "CampaignResult", "CompareResult", "load_model",
    "load_design", "design", "simulate", "campaign", "compare", "NetmpcError", "ModelError",
    "ScenarioError", "DesignError", "DesignFileError", "RunError",
]
