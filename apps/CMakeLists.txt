# Executables land here.
