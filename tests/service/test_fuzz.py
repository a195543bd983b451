"""Fuzz the operator API from its own OpenAPI document (schemathesis): whatever the input, no
500, no traceback, and every answer as documented (status code, content type, schema).

Bounded for CI: 150 examples over all operations per mode (valid and invalid inputs),
derandomized so that a failure repeats.
The SSE stream is left out: it never ends, by design (``test_uvicorn`` covers it).
"""

from __future__ import annotations

from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings

from tests.service.conftest import steps


@pytest.fixture(scope="module")
def api_schema(field_parts: tuple[Any, Any, Any]) -> Any:
    from missionctl.dry_run import dry_run
    from missionctl.service.api import create_app
    from missionctl.service.mapview import MapSlicer, map_view
    from missionctl.service.served import ServedMission

    mission, grid, planner = field_parts
    served = ServedMission(dry_run(mission, voxel_map=grid, planner=planner))
    steps(served, 20)
    homes = {n: a.primitives.home_m() for n, a in served.run.agents.items()}
    app = create_app(
        served, map_view=map_view(grid, homes), map_slicer=MapSlicer(grid), allowed_hosts=None
    )
    return schemathesis.openapi.from_asgi("/openapi.json", app).exclude(path="/api/events/stream")


@pytest.mark.parametrize("mode", ["positive", "negative"])
def test_no_input_makes_a_server_error(api_schema: Any, mode: str) -> None:
    from schemathesis import GenerationMode
    from schemathesis.checks import positive_data_acceptance

    strategy = api_schema.as_strategy(GenerationMode(mode))

    @given(case=strategy)
    @settings(
        max_examples=150,
        deadline=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )
    def check(case: Any) -> None:
        # A schema-valid request may still be refused for where it points: a location in rock
        # (422 with the nearest free point) or a height outside the map; any other 422 for
        # valid data is a failure.
        response = case.call_and_validate(excluded_checks=[positive_data_acceptance])
        if mode == "positive":
            assert response.status_code < 400 or response.status_code in (404, 409, 422), (
                response.text
            )
        if mode == "positive" and response.status_code == 422:
            body = response.json()
            assert "nearest_free_m" in body or "outside the map's heights" in body["detail"], body
        assert response.status_code < 500, response.text
        assert "Traceback" not in response.text
        if response.status_code >= 400:
            detail = response.json()["detail"]
            assert isinstance(detail, str) and "\n" not in detail

    check()
