"""Mission results: the report contract (JSON), tables like the reference paper's, and plots."""

from missionctl.report.model import AgentReport, MissionReport, TaskReport, report_json
from missionctl.report.tables import agent_table, mission_table, task_table

__all__ = [
    "AgentReport",
    "MissionReport",
    "TaskReport",
    "agent_table",
    "mission_table",
    "report_json",
    "task_table",
]
