"""DOC swarm planner, monitor and launcher."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'doc_planner'
HERE = os.path.dirname(os.path.abspath(__file__))

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        # The quickstart and paper scenarios ship with the package so 'doc-swarm run quickstart' works anywhere.
        ('share/' + PACKAGE + '/scenarios', sorted(os.path.relpath(p, HERE) for p in glob(os.path.join(HERE, '..', '..', 'scenarios', '*.yaml')))),
        # On PATH after 'source install/setup.bash' (colcon adds <prefix>/bin).
        ('bin', ['scripts/doc-swarm']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DOC swarm maintainers',
    maintainer_email='maintainers@doc-swarm.dev',
    description='DOC swarm planner, monitor and launcher.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'planner = doc_planner.planner_node:main',
        'monitor = doc_planner.monitor_node:main',
        'doc-swarm = doc_planner.cli:main',
    ]},
)
