import numpy as np

from deimos.integrations.vector_batches import flatten, replace_rows, same_step_info


def test_flatten_concatenates_dict_and_tuple_parts_per_row() -> None:
    obs = {"a": np.arange(4).reshape(2, 2), "b": (np.ones((2, 1, 2)), np.zeros((2, 0)))}
    out = flatten(obs, 2)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, [[0, 1, 1, 1], [2, 3, 1, 1]])
    assert flatten({}, 3).shape == (3, 0)


def test_replace_rows_copies_and_swaps_in_single_observations() -> None:
    obs = {"x": np.zeros((3, 2)), "y": (np.zeros(3),)}
    out = replace_rows(obs, {1: {"x": np.array([5.0, 6.0]), "y": (7.0,)}})
    np.testing.assert_array_equal(out["x"], [[0, 0], [5, 6], [0, 0]])
    np.testing.assert_array_equal(out["y"][0], [0, 7, 0])
    assert not obs["x"].any()  # the input is untouched


def test_same_step_info_takes_a_done_envs_entries_from_its_final_info() -> None:
    done = np.array([False, True, False])
    info = {"x": np.array([1.0, 0.0, 3.0]), "_x": np.array([True, True, True]),
            "reset_only": np.array([9, 9, 9]), "_reset_only": np.array([False, True, False]),
            "final_info": {"x": np.array([0.0, 2.5, 0.0]), "_x": np.array([False, True, False]),
                           "step_only": np.array([0, 4, 0]),
                           "_step_only": np.array([False, True, False])},
            "final_obs": np.array([None, np.zeros(2), None], dtype=object)}
    out = same_step_info(info, done)
    np.testing.assert_array_equal(out["x"], [1.0, 2.5, 3.0])
    np.testing.assert_array_equal(out["_x"], [True, True, True])
    np.testing.assert_array_equal(out["_reset_only"], [False, False, False])
    np.testing.assert_array_equal(out["step_only"], [0, 4, 0])
    np.testing.assert_array_equal(out["_step_only"], [False, True, False])
    assert same_step_info(info, np.zeros(3, dtype=bool)) is info
