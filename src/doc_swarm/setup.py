"""DOC swarm bringup and tooling: the doc-swarm launcher and CLI, monitor node, scoring, compare, plots, recorder."""
from setuptools import find_packages, setup

PACKAGE = 'doc_swarm'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', ['launch/doc_swarm.launch.py']),
        # On PATH after 'source install/setup.bash' (colcon adds <prefix>/bin).
        ('bin', ['scripts/doc-swarm']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DOC swarm maintainers',
    maintainer_email='maintainers@doc-swarm.dev',
    description='DOC swarm launcher, monitor and tooling.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'monitor = doc_swarm.monitor_node:main',
        'doc-swarm = doc_swarm.cli:main',
    ]},
)
