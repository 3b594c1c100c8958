"""The three models: they learn a separable set, one seed gives one model, files round-trip or fail clearly."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("sklearn")

from vpi_sumo.baselines.features import aggregate_features  # noqa: E402
from vpi_sumo.baselines.models import MODEL_NAMES, make_model, model_class  # noqa: E402
from vpi_sumo.baselines.protocol import intent_scores  # noqa: E402
from vpi_sumo.baselines.store import META_KEY  # noqa: E402
from vpi_sumo.errors import InputError  # noqa: E402


def fit(name, tiny, samples, as_labels, **extra):
    model = make_model(name, dict(tiny[name], **extra))
    model.fit([s.buffer for s in samples], as_labels(samples))
    return model


@pytest.fixture(scope="module")
def trained(tiny, train_set, as_labels):
    return {name: fit(name, tiny, train_set, as_labels) for name in MODEL_NAMES}


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_learns_a_separable_set(name, trained, test_set, as_labels):
    model = trained[name]
    pred = model.predict([s.buffer for s in test_set])
    assert intent_scores(as_labels(test_set), pred)["accuracy"] >= 0.9
    p = model.predict_proba([s.buffer for s in test_set])
    assert p.shape == (len(test_set),) and np.all((p >= 0) & (p <= 1))


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_one_seed_gives_identical_predictions(name, trained, tiny, train_set, test_set, as_labels):
    again = fit(name, tiny, train_set, as_labels)
    buffers = [s.buffer for s in test_set]
    np.testing.assert_array_equal(again.predict_proba(buffers), trained[name].predict_proba(buffers))


@pytest.mark.parametrize("name", ["lstm", "capformer"])
def test_another_seed_gives_another_model(name, trained, tiny, train_set, test_set, as_labels):
    other = fit(name, tiny, train_set, as_labels, seed=1)
    buffers = [s.buffer for s in test_set]
    assert not np.array_equal(other.predict_proba(buffers), trained[name].predict_proba(buffers))


def test_early_stopping_keeps_the_best_epoch(trained):
    for name in ("lstm", "capformer"):
        info = trained[name].fit_info
        assert 1 <= info["best_epoch"] <= info["epochs_run"] <= 40
        assert info["n_val"] > 0 and info["n_fit"] + info["n_val"] == info["n_train"]


def test_svm_decision_matches_scikit_learn(trained, train_set, test_set, as_labels):
    from sklearn.svm import SVC

    svm = trained["svm"]
    x = np.stack([aggregate_features(s.buffer) for s in train_set])
    scale = np.where(x.std(axis=0) > 1e-9, x.std(axis=0), 1.0)
    z = (x - x.mean(axis=0)) / scale
    ref = SVC(kernel="rbf", gamma=0.1, C=1.0).fit(z, as_labels(train_set))
    xt = np.stack([aggregate_features(s.buffer) for s in test_set])
    expected = ref.decision_function((xt - x.mean(axis=0)) / scale)
    got = svm.decision_function([s.buffer for s in test_set])
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(svm.predict([s.buffer for s in test_set]), (expected >= 0).astype(int))


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_save_and_load_round_trip(name, trained, test_set, tmp_path):
    path = tmp_path / model_class(name).file_name()
    trained[name].save(path)
    loaded = model_class(name).load(path)
    buffers = [s.buffer for s in test_set]
    np.testing.assert_allclose(loaded.predict_proba(buffers), trained[name].predict_proba(buffers), rtol=0,
                               atol=1e-12)
    assert not list(tmp_path.glob("*.tmp"))


def test_missing_file_names_the_file(tmp_path):
    path = tmp_path / "lstm.npz"
    with pytest.raises(InputError, match="lstm.npz: model file not found"):
        model_class("lstm").load(path)


def test_a_model_of_another_kind_is_refused(trained, tmp_path):
    path = tmp_path / "capformer.npz"
    trained["svm"].save(path)  # an SVM file under the CAPformer's name
    with pytest.raises(InputError, match=r"capformer.npz: holds a 'svm' model, expected 'capformer'"):
        model_class("capformer").load(path)


def test_a_foreign_file_is_refused(tmp_path):
    path = tmp_path / "svm.npz"
    path.write_bytes(b"not a model")
    with pytest.raises(InputError, match="svm.npz: not a readable model file"):
        model_class("svm").load(path)
    np.savez(tmp_path / "plain.npz", x=np.zeros(3))
    shutil.move(tmp_path / "plain.npz", path)
    with pytest.raises(InputError, match="no __meta__ record"):
        model_class("svm").load(path)


def rewrite(path, edit_meta=None, edit_arrays=None):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop(META_KEY)))
    if edit_meta:
        edit_meta(meta)
    if edit_arrays:
        edit_arrays(arrays)
    with open(path, "wb") as fh:
        np.savez(fh, **{META_KEY: np.array(json.dumps(meta))}, **arrays)


def test_mismatched_features_or_format_are_refused(trained, tmp_path):
    path = tmp_path / "lstm.npz"
    trained["lstm"].save(path)
    rewrite(path, edit_meta=lambda m: m["features"].reverse())
    with pytest.raises(InputError, match="lstm.npz: model was trained on other features"):
        model_class("lstm").load(path)
    trained["lstm"].save(path)
    rewrite(path, edit_meta=lambda m: m.update(format=99))
    with pytest.raises(InputError, match="lstm.npz: model file format 99"):
        model_class("lstm").load(path)


def test_weights_that_do_not_fit_the_network_are_refused(trained, tmp_path):
    path = tmp_path / "lstm.npz"
    trained["lstm"].save(path)
    rewrite(path, edit_meta=lambda m: m["config"].update(hidden=24))  # record says 24, weights are 16
    with pytest.raises(InputError, match="lstm.npz: weights do not fit the BiLSTM network"):
        model_class("lstm").load(path)
    trained["svm"].save(tmp_path / "svm.npz")
    rewrite(tmp_path / "svm.npz", edit_arrays=lambda a: a.update(mean=np.zeros(5)))
    with pytest.raises(InputError, match=r"svm.npz: array 'mean' has shape \(5,\)"):
        model_class("svm").load(tmp_path / "svm.npz")


def test_training_needs_both_intents(tiny, train_set):
    only_yielding = [s for s in train_set if s.intent == "yielding"]
    with pytest.raises(InputError, match="non_yielding"):
        make_model("svm").fit([s.buffer for s in only_yielding], np.zeros(len(only_yielding), dtype=int))


def test_unknown_config_key_is_an_input_error():
    with pytest.raises(InputError, match="lstm.hiden: unknown key"):
        make_model("lstm", {"hiden": 3})
    with pytest.raises(InputError, match="unknown baseline model"):
        make_model("gru")
