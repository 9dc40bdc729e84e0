"""Build script for the hip_reflex ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'hip_reflex'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    package_data={'sim_bridge': ['urdf/*.urdf']},
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='hip_reflex maintainers',
    maintainer_email='maintainers@hip-reflex.invalid',
    description='Hip-strategy push-recovery reflex for a point-foot biped.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'reflex_node = hip_reflex.nodes.reflex_node:main',
            'disturbance_classifier = hip_reflex.nodes.classifier_node:main',
            'primitive_generator = hip_reflex.nodes.generator_node:main',
            'lqr_fallback = hip_reflex.nodes.lqr_node:main',
            'sim_bridge = sim_bridge.node:main',
            'push_demo = hip_reflex.eval.demo:main',
            'sweep = hip_reflex.eval.sweep_cli:main',
        ],
    },
)
