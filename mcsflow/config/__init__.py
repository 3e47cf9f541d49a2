"""Study configuration: frozen, validated sections loaded from TOML.

``load_study(path)`` returns a :class:`Study`; every error is a one-line
:class:`mcsflow.errors.ConfigError` naming the key path and the reason.
"""

from mcsflow.config.study import Study, load_study, study_from_dict

__all__ = ["Study", "load_study", "study_from_dict"]
