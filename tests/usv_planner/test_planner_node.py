"""coverage_planner over real DDS: latched plan at start, service, bad requests."""

from __future__ import annotations

import pytest
from planner_helpers import mission_doc, write

from support.nodes import MISSIONS
from usv_common import topics
from usv_common.ros import qos

pytestmark = pytest.mark.ros


def test_plans_at_start_serves_requests_and_survives_bad_ones(node_process, ros_node, tmp_path):
    from nav_msgs.msg import Path

    from usv_msgs.msg import CoveragePlan, PathSegment
    from usv_msgs.srv import PlanMission

    proc = node_process(
        "usv_planner",
        "coverage_planner",
        params={"mission_file": str(MISSIONS / "paper_lake.geojson")},
    )
    plans, paths = [], []
    ros_node.create_subscription(CoveragePlan, topics.COVERAGE_PLAN, plans.append, qos.LATCHED)
    ros_node.create_subscription(Path, topics.COVERAGE_PATH, paths.append, qos.LATCHED)
    assert ros_node.spin_until(lambda: plans and paths, 120.0), proc.output()
    plan = plans[0]
    assert plan.header.frame_id == "map" and plan.mission_name == "paper_lake"
    # >= 0.98: the paper lake's 0.98999 shortfall is held strictly in test_planner_api.
    assert plan.turns > 0 and plan.swept_fraction >= 0.98 and len(plan.cells) > 0
    assert len(plan.path.poses) == len(paths[0].poses) > 10
    assert plan.segments[0].start_index == 0
    assert plan.segments[-1].end_index == len(plan.path.poses) - 1
    assert {s.type for s in plan.segments} == {
        PathSegment.TYPE_LANE,
        PathSegment.TYPE_TURN,
        PathSegment.TYPE_TRANSIT,
    }
    assert "planned 'paper_lake'" in proc.output()

    client = ros_node.create_client(PlanMission, topics.PLAN_MISSION_SERVICE)
    assert client.wait_for_service(timeout_sec=60.0)

    def call(**fields):
        req = PlanMission.Request(**fields)
        future = client.call_async(req)
        assert ros_node.spin_until(future.done, 120.0)
        return future.result()

    doc = mission_doc()
    doc["features"][1]["geometry"]["coordinates"] = [[]]  # empty ring
    bad = write(tmp_path, doc, "empty_ring.geojson")
    res = call(mission_file=str(bad), publish=True)
    assert not res.success and "empty_ring.geojson" in res.message and "ring 0" in res.message
    assert "\n" not in res.message
    res = call(mission_file=str(tmp_path / "nowhere.geojson"))
    assert not res.success and "cannot read" in res.message
    good = write(tmp_path, mission_doc(), "good.geojson")
    res = call(mission_file=str(good), lane_spacing=3.0, publish=True)
    assert res.success, res.message
    assert res.plan.lane_spacing == 3.0 and res.plan.mission_name == "test"
    assert ros_node.spin_until(lambda: plans[-1].mission_name == "test", 60.0)
    res = call(mission_file=str(good), use_start_pose=True, start_x=0.0, start_y=500.0)
    assert not res.success and "start" in res.message
    assert proc.alive()
