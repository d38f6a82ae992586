"""The paper's human study as software: a web app for participants, a store, the analysis, simulated runs.

``oeg study serve`` (:mod:`.server`), ``oeg study analyze`` (:mod:`.analysis`),
``oeg study simulate`` (:mod:`.simulate`); a study is a YAML file
(:mod:`.config`), its robot plan and each condition's explanations are
computed once (:mod:`.scenario`) and kept in the study's SQLite file
(:mod:`.store`) with every answer. See docs/study.md.
"""
