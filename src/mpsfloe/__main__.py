from mpsfloe.cli import main

raise SystemExit(main())
