"""A study is data: the protocol models, loaded from YAML and validated on load.

A protocol (``study_protocols/<name>.yaml``) says everything that happens to a participant: the
domain, the feedback formats offered, the training phase, where psi and C come from, the
conditions (a strategy of ``app.afs.strategies`` with its parameters), the questionnaires, the
counterbalancing scheme and the recruitment settings. The step machine reads it; it never
hard-codes a study.

Validation runs in two passes so that a bad protocol is refused with *every* problem, each with
its field path: pydantic checks each field (types, ranges, known names, a questionnaire in a
slot where it can be asked), then the checks that need several fields run on every section that
passed on its own (a fixed format among the offered formats, the domain actually loads and has
enough states, psi and C can come from where the protocol says, ...).
"""

from __future__ import annotations

from app.study.protocol.checks import protocol_from_dict
from app.study.protocol.files import (
    PROTOCOL_NAME,
    StrictLoader,
    list_protocols,
    load_protocol,
    protocol_dirs,
    protocol_path,
    yaml_problem,
)
from app.study.protocol.schema import (
    MAX_PERMUTED_CONDITIONS,
    PROTOCOL_DIR,
    CompletionSpec,
    ConditionSpec,
    CounterbalancingSpec,
    DomainSpec,
    InstructionPage,
    PreferenceSpec,
    Protocol,
    ProtocolError,
    QueriesSpec,
    QuestionnaireSchedule,
    RecruitmentSpec,
    TLXSpec,
    TrainingSpec,
    _grid_from_text,
    shipped_layouts,
)

__all__ = ["MAX_PERMUTED_CONDITIONS", "PROTOCOL_DIR", "PROTOCOL_NAME", "CompletionSpec",
           "ConditionSpec", "CounterbalancingSpec", "DomainSpec", "InstructionPage",
           "PreferenceSpec", "Protocol", "ProtocolError", "QueriesSpec", "QuestionnaireSchedule",
           "RecruitmentSpec", "StrictLoader", "TLXSpec", "TrainingSpec", "_grid_from_text",
           "list_protocols", "load_protocol", "protocol_dirs", "protocol_from_dict",
           "protocol_path", "shipped_layouts", "yaml_problem"]
