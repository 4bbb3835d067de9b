"""The referee study: export scenarios from bags, the web page, scoring (paper Table 2)."""
