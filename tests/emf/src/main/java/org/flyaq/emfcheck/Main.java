package org.flyaq.emfcheck;

import java.io.IOException;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;
import java.util.ArrayList;
import java.util.Collection;
import java.util.List;
import java.util.Map;
import java.util.TreeSet;
import java.util.stream.Stream;

import org.eclipse.emf.common.util.BasicDiagnostic;
import org.eclipse.emf.common.util.Diagnostic;
import org.eclipse.emf.common.util.URI;
import org.eclipse.emf.ecore.EObject;
import org.eclipse.emf.ecore.EPackage;
import org.eclipse.emf.ecore.EStructuralFeature;
import org.eclipse.emf.ecore.resource.Resource;
import org.eclipse.emf.ecore.resource.ResourceSet;
import org.eclipse.emf.ecore.resource.impl.ResourceSetImpl;
import org.eclipse.emf.ecore.util.Diagnostician;
import org.eclipse.emf.ecore.util.EcoreUtil;
import org.eclipse.emf.ecore.xmi.impl.EcoreResourceFactoryImpl;
import org.eclipse.emf.ecore.xmi.impl.XMIResourceFactoryImpl;

/**
 * Loads every flyaq metamodel and model with Eclipse EMF, resolves all proxies and runs the Diagnostician.
 *
 * <p>Usage: {@code Main REPO [OUTPUT_DIR...]}. Metamodels are every {@code .ecore} below {@code REPO/metamodels},
 * {@code REPO/examples} and the output folders; models are every {@code REPO/examples/**}{@code /mission.xmi} and
 * every {@code .xmi} below the output folders. Prints one line per file ({@code OK} or {@code FAIL}) and exits 1 if
 * any file has an error or an unresolved reference.
 */
public final class Main {

    private Main() {
    }

    public static void main(String[] args) throws IOException {
        if (args.length < 1) {
            System.err.println("usage: Main REPO [OUTPUT_DIR...]");
            System.exit(2);
        }
        Path repo = Paths.get(args[0]).toAbsolutePath().normalize();
        List<Path> ecores = new ArrayList<>();
        List<Path> models = new ArrayList<>();
        ecores.addAll(find(repo.resolve("metamodels"), ".ecore"));
        ecores.addAll(find(repo.resolve("examples"), ".ecore"));
        for (Path p : find(repo.resolve("examples"), ".xmi")) {
            if (p.getFileName().toString().equals("mission.xmi")) {
                models.add(p);
            }
        }
        for (int i = 1; i < args.length; i++) {
            Path out = Paths.get(args[i]).toAbsolutePath().normalize();
            ecores.addAll(find(out, ".ecore"));
            models.addAll(find(out, ".xmi"));
        }

        ResourceSet rs = new ResourceSetImpl();
        Map<String, Object> factories = rs.getResourceFactoryRegistry().getExtensionToFactoryMap();
        factories.put("ecore", new EcoreResourceFactoryImpl());
        factories.put("*", new XMIResourceFactoryImpl());

        int failures = 0;
        List<Resource> loaded = new ArrayList<>();
        // Metamodels first: register each package by its nsURI, and map the nsURI onto the file so that a reference
        // by nsURI (extensions: "http://flyaq.org/mml/1.0#//Task") and one by file path reach the same resource.
        for (Path p : ecores) {
            URI uri = URI.createFileURI(p.toString());
            try {
                Resource r = rs.getResource(uri, true);
                for (EObject root : r.getContents()) {
                    if (root instanceof EPackage pkg) {
                        rs.getPackageRegistry().put(pkg.getNsURI(), pkg);
                        rs.getURIConverter().getURIMap().put(URI.createURI(pkg.getNsURI()), uri);
                    }
                }
                loaded.add(r);
            } catch (RuntimeException e) {
                System.out.println("FAIL " + repo.relativize(p) + ": cannot load: " + oneLine(e));
                failures++;
            }
        }
        for (Path p : models) {
            try {
                loaded.add(rs.getResource(URI.createFileURI(p.toString()), true));
            } catch (RuntimeException e) {
                System.out.println("FAIL " + display(repo, p) + ": cannot load: " + oneLine(e));
                failures++;
            }
        }

        EcoreUtil.resolveAll(rs);
        Map<EObject, Collection<EStructuralFeature.Setting>> unresolved =
                EcoreUtil.UnresolvedProxyCrossReferencer.find(rs);

        for (Resource r : loaded) {
            String name = display(repo, Paths.get(r.getURI().toFileString()));
            List<String> problems = new ArrayList<>();
            for (Resource.Diagnostic d : r.getErrors()) {
                problems.add("load error: " + d.getMessage() + " (line " + d.getLine() + ")");
            }
            for (Map.Entry<EObject, Collection<EStructuralFeature.Setting>> e : unresolved.entrySet()) {
                for (EStructuralFeature.Setting s : e.getValue()) {
                    if (s.getEObject().eResource() == r) {
                        problems.add("unresolved reference " + s.getEStructuralFeature().getName() + " -> "
                                + EcoreUtil.getURI(e.getKey()));
                    }
                }
            }
            int objects = 0;
            for (EObject root : r.getContents()) {
                BasicDiagnostic diag = Diagnostician.INSTANCE.createDefaultDiagnostic(root);
                Diagnostician.INSTANCE.validate(root, diag, Diagnostician.INSTANCE.createDefaultContext());
                for (Diagnostic child : diag.getChildren()) {
                    if (child.getSeverity() >= Diagnostic.ERROR) {
                        problems.add("diagnostician: " + child.getMessage());
                    }
                }
                objects++;
                for (var it = root.eAllContents(); it.hasNext(); it.next()) {
                    objects++;
                }
            }
            if (problems.isEmpty()) {
                System.out.println("OK " + name + " (" + objects + " objects)");
            } else {
                failures++;
                for (String problem : new TreeSet<>(problems)) {
                    System.out.println("FAIL " + name + ": " + problem);
                }
            }
        }
        System.out.println((failures == 0 ? "all valid: " : failures + " file(s) failed of ") + loaded.size()
                + " loaded (" + ecores.size() + " metamodels, " + models.size() + " models)");
        System.exit(failures == 0 ? 0 : 1);
    }

    private static List<Path> find(Path root, String suffix) throws IOException {
        if (!Files.isDirectory(root)) {
            return List.of();
        }
        try (Stream<Path> s = Files.walk(root)) {
            return s.filter(Files::isRegularFile)
                    .filter(p -> p.getFileName().toString().endsWith(suffix))
                    .filter(p -> !p.toString().contains("/target/"))
                    .sorted()
                    .toList();
        }
    }

    private static String display(Path repo, Path p) {
        Path abs = p.toAbsolutePath().normalize();
        return abs.startsWith(repo) ? repo.relativize(abs).toString() : abs.toString();
    }

    private static String oneLine(Throwable e) {
        Throwable t = e;
        while (t.getCause() != null && t.getCause() != t) {
            t = t.getCause();
        }
        String msg = String.valueOf(t.getMessage());
        int nl = msg.indexOf('\n');
        return t.getClass().getSimpleName() + ": " + (nl >= 0 ? msg.substring(0, nl) : msg);
    }
}
