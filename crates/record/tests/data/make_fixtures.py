# Makes the .npz fixtures of tests/npz_fixtures.rs with numpy (run from this directory:
# python make_fixtures.py). Values are exact in binary so the test can recompute them.
import numpy as np

E, T, O, G, A = 3, 5, 10, 3, 4
e, t, i = np.meshgrid(np.arange(E), np.arange(T + 1), np.arange(O), indexing="ij")
obs = e + 0.5 * t + 0.25 * i                       # float64 [E, T+1, O]
e, t, i = np.meshgrid(np.arange(E), np.arange(T + 1), np.arange(G), indexing="ij")
ag = e - 0.125 * t + i                             # float64 [E, T+1, G]
g = np.broadcast_to(10.0 + e[:, :1, :] + i[:, :1, :], (E, T + 1, G)).copy()  # T+1 rows, as the dicts have
e, t, i = np.meshgrid(np.arange(E), np.arange(T), np.arange(A), indexing="ij")
acs = (0.5 * e - 0.25 * t + 0.125 * i).astype(np.float32)
is_success = (np.arange(T)[None, :] >= 3) & (np.arange(E)[:, None] != 1)   # bool [E, T]
np.savez("stacked_f64.npz", acs=acs, obs=obs, ag=ag, g=g, info_is_success=is_success.astype(np.float64))

# The reference layout: obs as a per-episode list of T+1 dicts -> a pickled object array.
obs_dicts = np.empty(E, dtype=object)
for k in range(E):
    obs_dicts[k] = [{"observation": obs[k, s], "achieved_goal": ag[k, s], "desired_goal": g[k, s]} for s in range(T + 1)]
info = np.empty(E, dtype=object)
for k in range(E):
    info[k] = [{"is_success": float(is_success[k, s])} for s in range(T)]
np.savez("reference_pickled.npz", acs=acs, obs=obs_dicts, info=info)
