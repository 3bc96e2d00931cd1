"""DOC swarm agent nodes, multi-agent host and simulation clock."""

from setuptools import find_packages, setup

PACKAGE = 'doc_agents'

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
    description='DOC swarm agent nodes, multi-agent host and simulation clock.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'agent = doc_agents.agent_node:main',
        'agent_host = doc_agents.host_node:main',
        'sim_clock = doc_agents.sim_clock_node:main',
        'swarm_sim = doc_agents.swarm_sim_node:main',
    ]},
)
