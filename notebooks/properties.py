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
# # Properties and counterexamples
#
# What the property-based falsification (`drmpc-verify falsify`, `drmpc_verify.monitors`)
# found: each property of the paper's theorems that the monitors check online, whether a
# counterexample was found, and every stored counterexample (`tests/counterexamples/*.toml`)
# replayed in the closed loop and plotted.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]
from IPython.display import display

from drmpc_verify.report import emit_summary, layer_status, load_scenarios, md

LAYER_OK, MISSING = layer_status("drmpc_verify.monitors:monitor",
                                 "drmpc_verify.sim:simulate")
SCENARIOS = load_scenarios(SCENARIO_FILES)
if not LAYER_OK:
    display(md(f"**The falsification layer ({', '.join(MISSING)}) is not in this build of the "
               "toolkit**: this report has nothing to show yet. It is built against the "
               "documented monitors and `drmpc-verify falsify` and will fill in when they exist."))
    emit_summary(f"not built: falsification layer missing ({', '.join(MISSING)})",
                 status="layer-missing", missing=MISSING)
