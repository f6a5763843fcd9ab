from glob import glob

from setuptools import find_packages, setup

package_name = 'omni_robot'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='GA-KF-RBFNN formation maintainers',
    maintainer_email='maintainers@example.com',
    description='Simulated four-wheel Swedish omni robot with an eq. 17 PID tracking node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'robot = omni_robot.robot_node:main',
            'base_sim = omni_robot.base_sim_node:main',
            'container = omni_robot.container:main',
            'standby = omni_robot.standby:main',
        ],
    },
)
