"""``railvib``: one command, the offline tools as its subcommands."""
from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from railvib_ros.cli.main import COMMANDS, main


def test_every_subcommand_runs_its_module_with_its_name_in_the_usage(capsys):
    for name, command in COMMANDS.items():
        module = importlib.import_module(f'railvib_ros.cli.{command.module}')
        with pytest.raises(SystemExit) as done:
            main([name, '--help'])
        assert done.value.code == 0
        assert capsys.readouterr().out.startswith(f'usage: railvib {name} '), module


def test_help_lists_the_commands():
    done = subprocess.run([sys.executable, '-m', 'railvib_ros.cli.main', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    for name, command in COMMANDS.items():
        assert f'  {name}' in done.stdout and command.summary in done.stdout


def test_an_unknown_command_is_refused_with_the_known_ones(capsys):
    with pytest.raises(SystemExit) as done:
        main(['simulat'])
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'simulat'" in err and 'model-info' in err


def test_the_arguments_reach_the_subcommand(capsys):
    assert main(['model-info', '--preset', 'physical']) == 0
    assert 'Hz' in capsys.readouterr().out
