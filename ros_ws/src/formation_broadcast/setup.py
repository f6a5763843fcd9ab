from glob import glob

from setuptools import find_packages, setup

package_name = 'formation_broadcast'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.xml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='GA-KF-RBFNN formation maintainers',
    maintainer_email='maintainers@example.com',
    description='Leader trajectories and broadcast leader-follower formation for omni robots.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'leader_trajectory = formation_broadcast.leader_trajectory_node:main',
            'formation_follower = formation_broadcast.follower_node:main',
            'formation_monitor = formation_broadcast.monitor_node:main',
            'run_tools = formation_broadcast.run_tools:main',
            'recorder = formation_broadcast.recorder_node:main',
            'replayer = formation_broadcast.replayer_node:main',
            'bag_recover = formation_broadcast.bag_recover:main',
            'report = formation_broadcast.report:main',
            'fault_relay = formation_broadcast.fault_relay_node:main',
            'formation_fuzzer = formation_broadcast.fuzzer_node:main',
        ],
    },
)
