from glob import glob

from setuptools import find_packages, setup

package_name = 'gakf_tuner'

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
    description='KF-RBFNN gain adapter, Lévy-flight GA, artifact and tuner node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'optimize = gakf_tuner.optimize:main',
            'tuner = gakf_tuner.tuner_node:main',
        ],
    },
)
