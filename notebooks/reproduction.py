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
# # Reproduction of Sec. VI
#
# The analogues of Figs. 3-10 of the paper from the toolkit's closed-loop simulator: the
# disturbance and both estimates, the optimal and applied inputs with the constraint index,
# the tracking errors `p_rf` and `p_fe`, and DRMPC against the baselines (robust MPC [34],
# min-max MPC [35]).  Each figure has the paper's stated observation beside the reproduced one,
# with a computed comparison.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]
from IPython.display import display

from drmpc_verify.report import emit_summary, layer_status, load_scenarios, md

LAYER_OK, MISSING = layer_status("drmpc_verify.sim:simulate")
SCENARIOS = load_scenarios(SCENARIO_FILES)
if not LAYER_OK:
    display(md(f"**The closed-loop simulator ({', '.join(MISSING)}) is not in this build of the "
               "toolkit**: no figure of Sec. VI can be reproduced yet. This report is built "
               "against the documented API `simulate(scenario, controller=..., duration=...)` "
               "and will fill in when the simulator exists."))
    emit_summary(f"not built: simulator layer missing ({', '.join(MISSING)})",
                 status="layer-missing", missing=MISSING)
