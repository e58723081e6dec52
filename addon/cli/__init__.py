"""The ``dltlab`` command: a thin layer over core, the check and the dataset generator.

Every subcommand takes --json and then prints one JSON object on stdout. Angles on the
command line and in JSON are degrees; lengths as given (mm, m). Exit codes
(``dltlab.errors``): 0 pass, 1 a valid run whose check fails, 2 bad input (one line on
stderr), 3 a broken environment (one line naming what is missing). Never a traceback.

* ``parser``         the commands and their options;
* ``core_commands``  tables, forward, estimate, decompose;
* ``check_command``  check;  ``dataset_command``  dataset, dataset verify;
* ``csv_input``, ``serialise``, ``text``, ``output``: reading CSV, JSON and text out.
"""

import re
import sys

from ..errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_SETUP, InputError, SetupError

# A number is a value, never an option, even when it starts with "-" and has an exponent
# ("-2.6e-05", as DLT parameters are printed), which argparse would take for an option.
_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
INTERRUPTED = 130


def _values(argv):
    """argv with negative numbers marked as values: a leading space, which argparse does
    not take for an option and float() and int() ignore."""
    return [" " + a if _NUMBER.match(a) else a for a in argv]


def main(argv=None):
    from .parser import build_parser

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(_values(argv))
    if args.cmd is None:
        parser.print_help()
        return EXIT_OK
    name = "dataset verify" if getattr(args, "dataset_cmd", None) == "verify" else args.cmd
    try:
        return args.func(args)
    except InputError as exc:
        print(f"dltlab {name}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SetupError as exc:
        print(f"dltlab {name}: {exc}", file=sys.stderr)
        return EXIT_SETUP
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] == "dltlab":
            raise                      # our own bug, not the environment
        print(f"dltlab {name}: the Python module {exc.name!r} is missing; install the pinned requirements "
              "(make venv, or pip install -r requirements.txt)", file=sys.stderr)
        return EXIT_SETUP
    except BrokenPipeError:            # stdout closed early (| head): not an error of ours
        sys.stdout = open("/dev/null", "w")
        return EXIT_OK
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        print(f"dltlab {name}: cannot read or write{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_SETUP
    except KeyboardInterrupt:
        print(f"dltlab {name}: interrupted; nothing half-written is left under its final name", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
