"""`ros2 launch doc_swarm doc_swarm.launch.py scenario:=quickstart out:=/tmp/qs [agents_per_process:=auto]`

The ROS-native way to start a run on an apt install of Jazzy: the nodes, executables and parameters
come from doc_swarm.graph (the one description the `doc-swarm run` launcher uses too). Unlike the
launcher, launch starts every node at once; the sim_clock holds the first tick until the plan is
latched. The monitor writes report.json into ``out`` when the horizon ends.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    from doc_swarm.graph import launch_graph
    run = launch_graph(LaunchConfiguration('scenario').perform(context), LaunchConfiguration('out').perform(context),
                       LaunchConfiguration('agents_per_process').perform(context))
    # Node names stay the executables' own (planner, monitor, sim_clock, /robot_<i>/agent, agent_host).
    return [Node(package=spec.package, executable=spec.executable, namespace=dict(spec.remappings).get('__ns', ''),
                 parameters=[{k: (str(v) if not isinstance(v, (bool, int, float)) else v)
                              for k, v in spec.parameters.items() if v is not None}],
                 output='log')
            for spec in run.nodes()]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='quickstart', description='scenario file or shipped name'),
        DeclareLaunchArgument('out', default_value='runs/launch', description='output directory (report.json)'),
        DeclareLaunchArgument('agents_per_process', default_value='auto',
                              description="robot nodes per process: an integer or 'auto'"),
        OpaqueFunction(function=_nodes),
    ])
