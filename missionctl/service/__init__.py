"""``missionctl serve``: a mission as a live service.

The operator HTTP API (:mod:`~missionctl.service.api`, FastAPI on uvicorn) over a served
:class:`~missionctl.mission.MissionRun` (:mod:`~missionctl.service.served`), the SQLite journal
it can be resumed from (:mod:`~missionctl.service.journal`), and the client of the ``task``,
``agent command`` and ``status`` commands (:mod:`~missionctl.service.client`). See
``docs/operator.md``.
"""
