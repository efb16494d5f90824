# Environment of the study3 stage (used with --use-conda; the default run uses .venv).
# Pins agree with pyproject.toml (tests/test_envs.py checks).
name: synergy-elbow-study3
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - pandas==3.1.2
      - pyarrow==26.0.1
      - scipy==1.17.1
      - scikit-learn==1.9.1
      - matplotlib==3.11.2
      - pydantic==2.14.4
      - PyYAML==6.0.4
      - mlflow==3.18.0
      - torch==2.13.0
      - --editable=..
