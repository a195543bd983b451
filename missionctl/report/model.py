"""The report model lives with the mission that builds it (:mod:`missionctl.mission.result`)."""

from missionctl.mission.result import AgentReport, MissionReport, TaskReport, report_json

__all__ = ["AgentReport", "MissionReport", "TaskReport", "report_json"]
