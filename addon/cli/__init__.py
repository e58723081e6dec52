"""The ``dltlab`` command: a thin layer over core, the check and the dataset generator.

Every subcommand takes --json and then prints one JSON object on stdout. Angles on the
command line and in JSON are degrees; lengths as given (mm, m). Exit codes
(``dltlab.errors``): 0 pass, 1 a valid run whose check fails, 2 bad input (one line on
stderr), 3 a broken environment (one line naming what is missing), 130 interrupted. No
traceback for any of them; one would mean a bug in dltlab itself.

* ``parser``         the commands and their options;
* ``core_commands``  tables, forward, estimate, decompose;
* ``check_command``  check;  ``dataset_command``  dataset, dataset verify;
* ``csv_input``, ``serialise``, ``text``, ``output``: reading CSV, JSON and text out.
"""

import os
import re
import sys

from ..errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_SETUP, InputError, SetupError

# A number is a value, never an option, even when it starts with "-" and has an exponent
# ("-2.6e-05", as DLT parameters are printed), which argparse would take for an option.
_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
INTERRUPTED = 130


def _values(argv):
    """argv with negative numbers marked as values: a leading space, which argparse does
    not take for an option and float() and int() ignore (``_unmark`` removes it from
    string values)."""
    return [" " + a if _NUMBER.match(a) else a for a in argv]


def _unmark(args):
    for k, v in vars(args).items():
        if isinstance(v, str) and v.startswith(" ") and _NUMBER.match(v[1:]):
            setattr(args, k, v[1:])
    return args


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    name = "dltlab"
    try:
        from .parser import build_parser

        parser = build_parser()
        args = _unmark(parser.parse_args(_values(argv)))
        if args.cmd is None:
            parser.print_help()
            return EXIT_OK
        name = "dataset verify" if getattr(args, "dataset_cmd", None) == "verify" else args.cmd
        code = args.func(args)
        sys.stdout.flush()             # a closed pipe shows here, not at exit
        return code
    except InputError as exc:
        return _fail(name, exc, EXIT_BAD_INPUT)
    except SetupError as exc:
        return _fail(name, exc, EXIT_SETUP)
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] == "dltlab":
            raise                      # our own bug, not the environment
        return _fail(name, f"the Python module {exc.name!r} is missing; install the pinned requirements "
                           "(make venv, or pip install -r requirements.txt)", EXIT_SETUP)
    except BrokenPipeError:            # stdout closed early (| head): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        return _fail(name, f"cannot read or write{where}: {exc.strerror or exc}", EXIT_SETUP)
    except KeyboardInterrupt:
        return _fail(name, "interrupted; nothing half-written is left under its final name", INTERRUPTED)


def _fail(name, message, code):
    print(f"{'dltlab ' + name if name != 'dltlab' else name}: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
