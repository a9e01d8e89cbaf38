# conda env create -f environment.yml && conda activate safediff && pip install --no-deps -e .
# Same versions as requirements.txt (tests/unit/test_packaging.py checks that they agree).
name: safediff
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - pybullet==3.2.7
      - numpy==2.4.6
      - numba==0.68.1
      - llvmlite==0.50.0
      - pandas==3.1.2
      - pyarrow==26.0.1
      - matplotlib==3.11.2
      - pillow==13.0.0
      - tabulate==0.10.0
      - tqdm==4.70.1
      - gymnasium==1.4.0
      - zarr==3.1.6
      - numcodecs==0.16.6
      - dask==2026.11.0
      - distributed==2026.11.0
      - diffusers==0.43.0
      - safetensors==0.8.0
      - meshcat==0.3.2
      - papermill==2.7.0
      - ipykernel==7.4.0
      - ipywidgets==8.1.9
      - jupyterlab==4.6.7
      - nbstripout==0.9.2
      - nbgrader==0.9.6
      - sphinx==9.0.4
      - myst-nb==1.4.0
      - sphinx-book-theme==1.4.0
      - ruff==0.17.7
      - pytest==9.2.0
      - pytest-xdist==3.9.0
      - stable-baselines3==2.9.2
