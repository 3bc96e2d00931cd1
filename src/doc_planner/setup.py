"""DOC swarm macroscopic planner: finite-volume PDE, costs, direct and indirect DOC, planner node."""
from setuptools import find_packages, setup

PACKAGE = 'doc_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DOC swarm maintainers',
    maintainer_email='maintainers@doc-swarm.dev',
    description='DOC swarm macroscopic planner and planner node.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'planner = doc_planner.planner_node:main',
    ]},
)
