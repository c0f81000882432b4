# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Design trade-offs
#
# What the design API (`drmpc_verify.design`) proposes for each scenario, next to the paper's
# own choices: the transient peak of the DOB (19) error system against the observer's speed,
# the largest disturbance bound `eta` that a design can admit, and the designs it proposes.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]
from IPython.display import display

from drmpc_verify.report import emit_summary, layer_status, load_scenarios, md

LAYER_OK, MISSING = layer_status("drmpc_verify.design:design")
SCENARIOS = load_scenarios(SCENARIO_FILES)
if not LAYER_OK:
    display(md(f"**The design layer ({', '.join(MISSING)}) is not in this build of the toolkit**: "
               "this report has nothing to show yet. It is built against the documented API "
               "`design(scenario, ...) -> DesignResult` and will fill in when the module exists."))
    emit_summary(f"not built: design layer missing ({', '.join(MISSING)})",
                 status="layer-missing", missing=MISSING)
