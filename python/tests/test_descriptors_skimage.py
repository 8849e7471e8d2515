"""The descriptors against scikit-image: runs ``bench/descriptors_skimage.py``, which dumps the
Rust LBP codes, quantised images, co-occurrence counts and properties of real Navcam foregrounds
(when ``DOWNLINK_DATA`` is set) and synthetic images, and compares them with
``skimage.feature.local_binary_pattern``, ``graycomatrix`` and ``graycoprops`` on the very same
arrays: codes and counts exactly, properties to 1e-12."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_descriptors_equal_scikit_image():
    pytest.importorskip("skimage", reason="scikit-image is not installed")
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not on PATH (the script builds the dump example)")
    args = [sys.executable, str(ROOT / "bench" / "descriptors_skimage.py"),
            "--count", "10", "--synthetic", "20"]
    out = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, env=dict(os.environ))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 mismatches" in out.stdout and out.stdout.rstrip().endswith("OK"), out.stdout
    # Every check ran (lbp, quantise, glcm counts, glcm props).
    for name in ("lbp codes:", "quantise:", "glcm counts:", "glcm props:"):
        assert name in out.stdout, out.stdout
