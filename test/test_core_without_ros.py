"""The layers in the folders: the planning core (dcc_planner_ros/core) and the physics simulation with its
whole-body controller (dcc_planner_ros/sim) import no ROS package at all (no rclpy, no message or
interface package), and the applications that run without ROS (dcc_planner_ros/apps:
walk, bench, replay, the toy) never import rclpy; only the adapters (dcc_planner_ros/ros) and the
command line's node and demo subcommands speak DDS.

The core is four rooms, each importing only the rooms before it: the model, the problem, the solvers,
the planning policies. No two modules of the package import each other, directly or in a circle, and
no module reads another's private attribute."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import dcc_planner_ros

PACKAGE = Path(dcc_planner_ros.__file__).parent


def _modules(layer: str) -> list[str]:
    """The modules of a layer, its sub-packages' included."""
    return sorted(".".join(p.relative_to(PACKAGE).with_suffix("").parts) for p in (PACKAGE / layer).rglob("*.py")
                  if p.name != "__init__.py")


ROOMS = ("model", "problem", "solvers", "planning")
"""The core's rooms, each importing only those before it (and core.settings)."""


CORE = _modules("core")
SIM = _modules("sim")
NO_RCLPY = [m for m in _modules("apps") if m not in ("apps.cli", "apps.demo")] + ["ros.mcap_log", "ros.node_topics"]
ROS = "('rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'builtin_interfaces', 'rcl_interfaces')"


def _imports_ros(modules: list[str], extra: str = "", only_rclpy: bool = False) -> str:
    """The ROS modules that importing `modules` loads ('' if none), in a fresh interpreter."""
    test = "m.split('.')[0] in ('rclpy',)" if only_rclpy else \
        f"(m.split('.')[0] in {ROS} or m.split('.')[0].endswith(('_msgs', '_interfaces')))"
    code = ("import sys\n" + extra + "".join(f"import dcc_planner_ros.{m}\n" for m in modules)
            + f"print(sorted(m for m in sys.modules if {test}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return out.strip().strip("[]")


def test_the_package_is_its_layers():
    assert {m.name for m in pkgutil.iter_modules([str(PACKAGE)])} == {"core", "ros", "apps", "sim"}
    assert {"core.problem.ocp", "core.planning.receding_horizon", "core.planning.planning_core",
            "core.planning.plan_data"} <= set(CORE)


def test_the_core_is_four_rooms():
    assert {m.name for m in pkgutil.iter_modules([str(PACKAGE / "core")])} == {*ROOMS, "settings"}
    assert {"core.model.robot_model", "core.problem.rows", "core.solvers.ipopt", "core.planning.warm_start",
            "core.planning.cold_start", "core.planning.mode_search", "core.planning.plan_checks"} <= set(CORE)


def _imports() -> dict[str, set[str]]:
    """Each module of the package -> the package's modules it imports (at the top or in a function)."""
    graph = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
        name = name.removesuffix(".__init__")
        package = name.split(".")[:-1] if not path.name == "__init__.py" else name.split(".")
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[:len(package) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                elif node.module and node.module.startswith("dcc_planner_ros."):
                    target = node.module.removeprefix("dcc_planner_ros.")
                else:
                    continue
                for alias in node.names:     # `from . import costs` imports a module
                    sub = f"{target}.{alias.name}" if target else alias.name
                    found.add(sub if (PACKAGE / (sub.replace(".", "/") + ".py")).exists() else target)
        graph[name] = {m for m in found if m and m != name}
    return graph


def test_each_room_imports_only_the_rooms_before_it():
    assert _imports()["core.settings"] == set(), "the settings beside the rooms import none of them"
    for module, imported in _imports().items():
        parts = module.split(".")
        if parts[0] != "core" or len(parts) < 3:
            continue
        room = ROOMS.index(parts[1])
        for other in imported:
            assert other.startswith("core."), (module, other)
            other_room = other.split(".")[1]
            assert other_room == "settings" or ROOMS.index(other_room) <= room, f"{module} imports {other}"


def test_no_two_modules_import_each_other_directly_or_in_a_circle():
    graph = _imports()
    state: dict[str, int] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for other in sorted(graph.get(module, ())):
            if state.get(other) == 1:
                raise AssertionError("import circle: " + " -> ".join(path[path.index(other):] + [other]))
            if other not in state:
                visit(other, path + [other])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


def test_the_circle_check_sees_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}}
    state: dict[str, int] = {}

    def visit(module):
        state[module] = 1
        for other in graph[module]:
            if state.get(other) == 1:
                return True
            if other not in state and visit(other):
                return True
        state[module] = 2
        return False

    assert visit("a")


def test_no_module_reads_another_objects_private_attribute():
    """``x._name`` only on ``self`` and ``cls``, in the package and its tests."""
    found = []
    for path in [*PACKAGE.rglob("*.py"), *(PACKAGE.parent / "test").rglob("*.py"),
                 *(PACKAGE.parent / "msg_conversion").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__") \
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert not found, found


def test_the_core_imports_no_ros_package():
    assert _imports_ros(CORE) == ""


def test_the_simulation_imports_no_ros_package():
    assert {"sim.physics_model", "sim.whole_body_qp"} <= set(SIM)
    assert _imports_ros(SIM) == ""


def test_the_check_sees_a_message_package_imported_by_a_core_module():
    # the same check, with a message import slipped in before the core: it must name it
    assert "std_msgs" in _imports_ros(CORE, extra="import std_msgs.msg\n")


def test_the_applications_without_ros_never_import_rclpy():
    assert _imports_ros(NO_RCLPY, only_rclpy=True) == ""
