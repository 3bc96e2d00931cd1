"""Topic registry, codecs and scenario loading for DOC swarm."""

import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'doc_msgs_py'
HERE = os.path.dirname(os.path.abspath(__file__))

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        # The quickstart and paper scenarios ship with the contracts so every package can find them by name.
        ('share/' + PACKAGE + '/scenarios', sorted(os.path.relpath(p, HERE) for p in glob(os.path.join(HERE, '..', '..', 'scenarios', '*.yaml')))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DOC swarm maintainers',
    maintainer_email='maintainers@doc-swarm.dev',
    description='Topic registry, codecs and scenario loading for DOC swarm.',
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)
