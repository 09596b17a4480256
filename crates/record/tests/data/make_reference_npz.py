# Makes the reference-layout .npz fixtures (run from this directory: python make_reference_npz.py).
#
# The reference's data-generation script collects, per episode, the T + 1 observation dicts
# returned by the Fetch environment, the T actions and the T info dicts, and saves the lists
# of episodes with `np.savez_compressed(file, acs=actions, obs=observations, info=infos)`; numpy
# turns the lists of dicts into pickled object arrays. This script builds the same structure
# for herd's PickAndPlace dimensions (observation 25, goals 3, action 4, 50 steps), with
# seeded random values, and writes:
#
# * reference_pick_place.npz - exactly that layout, as today's numpy writes it (pickle
#   protocol 4, `numpy._core` names, is_success a numpy float32 scalar as Fetch returns it);
# * reference_pick_place_numeric.npz - the same values stacked into numeric arrays (the
#   layout herd read before), which the tests compare the import against;
# * reference_pick_place_protocol2.npz - the same arrays pickled with protocol 2 under the
#   `numpy.core` names, as numpy before 1.17 (2018, when the reference ran) wrote them;
# * reference_evil.npz - the layout with an object in one observation dict whose pickle
#   calls os.system; a safe reader must refuse it without running it.
import io
import os
import pickle
import zipfile

import numpy as np

E, T, O, G, A = 3, 50, 25, 3, 4
rng = np.random.default_rng(0)
obs = rng.uniform(-1.0, 1.0, size=(E, T + 1, O))
ag = rng.uniform(0.3, 0.7, size=(E, T + 1, G))
g = np.repeat(rng.uniform(0.3, 0.7, size=(E, 1, G)), T + 1, axis=1)
acs = rng.uniform(-1.0, 1.0, size=(E, T, A))
success = rng.uniform(size=(E, T)) < 0.4


def episodes(observation_of=lambda e, t: obs[e, t].copy()):
    actions, observations, infos = [], [], []
    for e in range(E):
        episode_obs = [{"observation": observation_of(e, 0), "achieved_goal": ag[e, 0].copy(),
                        "desired_goal": g[e, 0].copy()}]
        episode_acs, episode_info = [], []
        for t in range(T):
            episode_acs.append(acs[e, t].copy())
            episode_info.append({"is_success": np.float32(success[e, t])})
            episode_obs.append({"observation": observation_of(e, t + 1),
                                "achieved_goal": ag[e, t + 1].copy(),
                                "desired_goal": g[e, t + 1].copy()})
        actions.append(episode_acs)
        observations.append(episode_obs)
        infos.append(episode_info)
    return actions, observations, infos


def object_array(nested):
    # What np.savez makes of a list of E lists of dicts: an object array of shape [E, steps].
    array = np.empty((len(nested), len(nested[0])), dtype=object)
    for e, row in enumerate(nested):
        for t, item in enumerate(row):
            array[e, t] = item
    return array


actions, observations, infos = episodes()
assert np.asarray(observations).shape == (E, T + 1)  # numpy stacks the dicts this way itself
np.savez_compressed("reference_pick_place.npz", acs=actions, obs=observations, info=infos)
np.savez("reference_pick_place_numeric.npz", acs=acs, obs=obs, achieved_goal=ag, desired_goal=g,
         info_is_success=success)


def save_protocol2(path, arrays):
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for key, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array_header_1_0(buffer, np.lib.format.header_data_from_array_1_0(array))
            data = pickle.dumps(array, protocol=2) if array.dtype == object else array.tobytes()
            # Old numpy's module names; protocol 2 names globals in newline-terminated text.
            buffer.write(data.replace(b"numpy._core", b"numpy.core"))
            archive.writestr(key + ".npy", buffer.getvalue())


save_protocol2("reference_pick_place_protocol2.npz",
               {"acs": np.asarray(actions), "obs": object_array(observations), "info": object_array(infos)})


class Evil:
    def __reduce__(self):
        return (os.system, ("echo herd-pickle-was-executed > pwned.txt",))


def evil_observation(e, t):
    return Evil() if (e, t) == (1, 7) else obs[e, t].copy()


actions, observations, infos = episodes(evil_observation)
np.savez_compressed("reference_evil.npz", acs=actions, obs=object_array(observations), info=infos)
