# Environment of the study2 stage (used with --use-conda; the default run uses .venv).
# Pins agree with pyproject.toml (tests/test_envs.py checks).
name: synergy-elbow-study2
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
      - statsmodels==0.15.0
      - torch==2.13.0
      - mujoco==4.0.1
      - gymnasium==1.4.0
      - stable-baselines3==2.9.2
      - --editable=..
