"""The judges' skip/fail rule (tests/judge_required.py): a missing judge skips here and fails on CI. This
module needs no judge, so the rule is checked on every machine, also where the judges are absent."""
import pytest


def test_missing_judge_skips_locally_and_fails_on_ci(monkeypatch):
    import judge_required

    monkeypatch.setattr(judge_required, "missing", lambda: ["dlib-bin"])
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="dlib-bin"):
        judge_required.require_judge()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must install"):
        judge_required.require_judge()


def test_missing_model_files_skip_locally_and_fail_on_ci(tmp_path, monkeypatch):
    import judge_required

    monkeypatch.setenv("FACERENDER_FACEAPI_MODELS", str(tmp_path))
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="face-api's model files are missing"):
        judge_required.require_faceapi()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must install"):
        judge_required.require_faceapi()
